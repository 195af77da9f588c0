"""How many questions a whole session asks, with the real grounder and synth behind the dialog's
pure loop: one per missing assumption, in the paper's words, never one about a sensor the blocked
action does not read or with the polarity that cannot help it ("Will you put a block on top of
the blue cube?" for a pickup of the red cube)."""

from __future__ import annotations

import pytest

from common import keys
from common.messages import SceneReply, WorldState
from common.propositions import sensor_valuation
from common.scenes import load_scene
from services.dialog.actions import Call
from services.dialog.loop import Session
from services.grounder.core import ground
from services.synth.core import synthesize
from services.synth.service import answer as synth_answer

RED_CLEAR = {"observed_cube_red": True, "understack_cube_red": False}
GREEN_CLEAR = {"observed_cube_green": True, "understack_cube_green": False}


def run_session(scene_name: str, instruction: str, reply: str = "yes") -> Session:
    """A session against the real pure cores, every question answered ``reply``."""
    scene = load_scene(scene_name)
    session = Session("questions")
    queue = list(session.on_utterance(instruction, scene=scene_name, execute=False))
    for _ in range(200):
        if session.done:
            return session
        if not queue:
            if session.state != "asking":
                raise AssertionError(f"the session waits in state {session.state}")
            queue = list(session.on_utterance(reply))
            continue
        action = queue.pop(0)
        if not isinstance(action, Call):
            continue
        if action.key == keys.SCENE:
            queue += session.on_reply(action.id, SceneReply(scene=scene))
        elif action.key == keys.WORLD:
            queue += session.on_reply(action.id, WorldState(world=scene,
                                                            sensors=sensor_valuation(scene)))
        elif action.key == keys.GROUND:
            queue += session.on_reply(action.id, ground(action.request.text, action.request.world))
        elif action.key == keys.SYNTHESIZE:
            queue += session.on_reply(action.id, synth_answer(action.request))
        else:
            raise AssertionError(f"unexpected call {action}")
    raise AssertionError("the session did not end")


@pytest.mark.parametrize("scene,instruction,asked,questions", [
    ("stacking-03", "Take the red cube", [RED_CLEAR],
     ["Will the red cube remain within reach and will you remove the block on top of the red "
      "cube?"]),
    ("stacking-03", "Take the red cube and put it on the green cube", [RED_CLEAR, GREEN_CLEAR],
     ["Will the red cube remain within reach and will you remove the block on top of the red "
      "cube?", "Will the green cube remain within reach and stay clear?"]),
    ("sorting-02", "Pick up the blue cube with your right hand",
     [{"observed_cube_blue": True}], ["Will the blue cube remain within reach?"]),
    ("sorting-02", "Pick up the blue cube and drop it in the right bin",
     [{"observed_cube_blue": True, "right_bin_clear": True}],
     ["Will the blue cube remain within reach and will the lid of the right bin be open?"]),
    # Two phrases, two questions: each cube with its own bin, not the rest lumped together.
    ("sorting-02", "Put the red cube in the left bin and the blue cube in the right bin",
     [{"observed_cube_red": True, "left_bin_clear": True},
      {"observed_cube_blue": True, "right_bin_clear": True}],
     ["Will the red cube remain within reach and will the lid of the left bin be open?",
      "Will the blue cube remain within reach and will the lid of the right bin be open?"]),
])
def test_yes_to_every_question_asks_one_per_missing_assumption(scene, instruction, asked,
                                                                questions):
    session = run_session(scene, instruction)
    assert session.plan.verdict == "realizable"
    assert [p.assumption.literals for p in session.questions.prompts] == asked
    assert [p.text for p in session.questions.prompts] == questions
    assert all(p.answer == "yes" for p in session.questions.prompts)


def test_no_to_the_pickup_question_does_not_ask_about_unrelated_cubes():
    session = run_session("stacking-03", "Take the red cube and put it on the green cube", "no")
    assert session.plan.verdict == "unrealizable"
    asked = [p.assumption.literals for p in session.questions.prompts]
    assert asked and asked[0] == RED_CLEAR
    # Whatever else is asked, it reads only sensors of the red and green cubes, never in the
    # polarity that blocks their action.
    for literals in asked:
        assert all("blue" not in name for name in literals), asked
        assert not any(name.startswith("understack_") and value
                       for name, value in literals.items()), asked
    assert len(asked) <= 3, asked
    assert session.transcript[-1].speaker == "robot"


def test_every_candidate_offered_makes_progress_and_has_the_blocked_actions_polarity():
    scene = load_scene("stacking-03")
    spec = ground("Take the red cube and put it on the green cube", scene).spec
    inputs = {v.name for v in spec.inputs}
    init = {k: v for k, v in sensor_valuation(scene).items() if k in inputs}
    outcome = synthesize(spec, init_state=init, mine=True, want_core=False)
    assert outcome.verdict == "unrealizable"
    assert [c.literals for c in outcome.candidates] == [RED_CLEAR]
    repaired = spec.with_conjuncts([outcome.candidates[0].conjunct()])
    again = synthesize(repaired, init_state=init, mine=True, want_core=False)
    assert [c.literals for c in again.candidates] == [GREEN_CLEAR]
    done = spec.with_conjuncts([outcome.candidates[0].conjunct(), again.candidates[0].conjunct()])
    assert synthesize(done, init_state=init).verdict == "realizable"


def test_spoken_questions_are_the_recorded_ones():
    session = run_session("sorting-02", "Pick up the blue cube and drop it in the right bin")
    robot_lines = [line.text for line in session.transcript if line.speaker == "robot"]
    assert [p.text for p in session.questions.prompts] == [t for t in robot_lines if t.endswith("?")]
