"""The interaction loop with fake services: the paper's two cases, an unsatisfiable
instruction, refusing everything, unclear answers, a service that is down, and bad input."""

from __future__ import annotations


from common import keys
from common.messages import ErrorReply, GroundReply, RobotStatus, SynthRequest
from common.scenes import load_scene
from common.spec import Assumption, Conjunct
from services.dialog.actions import Call, Limits, Speak
from services.dialog.loop import Session
from services.dialog.tests.fakes import (FakeStack, FakeSynth, grounding, paper_spec, records,
                                         says, scope)

BLUE = Assumption(formula="observed_cube_blue", literals={"observed_cube_blue": True},
                  blocked_goal='"Pick up the blue block with your right hand" (formula 2)')
RED_CLEAR = Assumption(formula="observed_cube_red & !understack_cube_red",
                       literals={"observed_cube_red": True, "understack_cube_red": False})
RED_SEEN = Assumption(formula="observed_cube_red", literals={"observed_cube_red": True},
                      blocked_goal='"Take the red cube" (formula 4)')
RED_FREE = Assumption(formula="!understack_cube_red", literals={"understack_cube_red": False},
                      blocked_goal='"Take the red cube" (formula 4)')


def sorting_case(**synth) -> tuple[Session, FakeStack]:
    spec = paper_spec("sort_pickup_blue")
    reply = grounding("sorting", spec, {"cube_blue_1": "the blue block"},
                      [scope("pickup", "right", "cube_blue_1", "pickup_right")],
                      plan="pick up the blue cube")
    fake = FakeSynth(ranked=[BLUE], repairs=[{BLUE.formula}], **synth)
    return Session("s1"), FakeStack(load_scene("sorting-01"), reply, fake)


def stacking_case(ranked=(RED_CLEAR,), repairs=({RED_CLEAR.formula},)) -> tuple[Session, FakeStack]:
    spec = paper_spec("stack_take_red")
    reply = grounding("stacking", spec, {"cube_red_1": "red cube"},
                      [scope("pickup", "right", "cube_red_1", "pickup_right")])
    fake = FakeSynth(ranked=list(ranked), repairs=[set(r) for r in repairs])
    return Session("s2"), FakeStack(load_scene("stacking-03"), reply, fake)


def test_paper_sorting_case_asks_one_question_in_the_users_words_and_executes():
    session, stack = sorting_case()
    out = stack.run(session, session.on_utterance(
        "Pick up the blue block with your right hand", scene="sorting-01"))
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]
    assert session.state == "asking"
    # The first synthesis is the plain spec, the second adds the perceived initial state.
    plain, init = stack.synth.requests
    assert plain.init_state is None and init.init_state == {
        "observed_cube_blue": True, "left_bin_clear": True, "right_bin_clear": True}
    assert init.mine
    out = stack.run(session, session.on_utterance("yeah"))
    assert session.done
    result = session.result
    assert result.verdict == "realizable" and result.executed and result.task_complete
    assert [(p.text, p.answer) for p in result.prompts] == [
        ("Will the blue block remain within reach?", "yes")]
    assert "[ENV_LIVENESS]" in result.spec and "observed_cube_blue" in result.spec
    assert "# source: perceived initial state" in result.spec
    (execute,) = stack.executed
    assert execute.promises == [BLUE]
    assert [(b.proposition, b.primitive, b.gripper, b.object) for b in execute.bindings] == [
        ("pickup_right", "pickup", "right", "cube_blue_1")]
    assert says(out)[-1] == "Done: the task is complete."
    assert [line.speaker for line in result.transcript] == [
        "user", "robot", "user", "robot", "robot"]
    assert isinstance(out[-1], Speak) and out[-1].kind == "done" and out[-1].result == result


def test_paper_stacking_case_asks_about_the_conjunction_in_one_question():
    session, stack = stacking_case()
    out = stack.run(session, session.on_utterance("Take the red cube", scene="stacking-03"))
    assert says(out, "prompt") == [
        "Will the red cube remain within reach and will you remove the block on top of the "
        "red cube?"]
    stack.run(session, session.on_utterance("of course"))
    assert session.result.task_complete
    assert stack.executed[0].promises == [RED_CLEAR]


GREEN_SEEN = Assumption(formula="observed_cube_green", literals={"observed_cube_green": True})


def test_no_moves_to_the_next_candidate_and_refused_formulas_are_never_proposed_again():
    session, stack = stacking_case(ranked=(RED_SEEN, RED_FREE, GREEN_SEEN),
                                   repairs=({GREEN_SEEN.formula},))
    stack.run(session, session.on_utterance("Take the red cube"))
    out = stack.run(session, session.on_utterance("nope"))
    assert says(out, "prompt") == ["Will you remove the block on top of the red cube?"]
    out = stack.run(session, session.on_utterance("it won't"))
    assert says(out, "prompt") == ["Will the green cube remain within reach?"]
    assert stack.synth.requests[-1].rejected == []  # the list of candidates was not used up
    stack.run(session, session.on_utterance("sure"))
    assert [p.answer for p in session.result.prompts] == ["no", "no", "yes"]
    assert session.result.task_complete


def test_realizable_with_the_initial_state_executes_without_asking():
    session, stack = sorting_case(realizable_with_init=True)
    out = stack.run(session, session.on_utterance("Pick up teh bleu block with your right hand"))
    assert says(out, "prompt") == [] and session.result.task_complete
    assert session.result.prompts == []
    # the grounding's own words for what it will do, never the user's typing echoed
    assert says(out)[0] == "Okay, I'll pick up the blue cube."


def test_unsatisfiable_instruction_is_explained_with_the_phrases_that_conflict():
    text = "Pick up the blue cube with your left hand, hold it in your left hand and drop it in the right bin"
    core = [Conjunct(section="sys_trans", formula="left_gripper -> !drop_right'",
                     source='"hold it in your left hand" (memory)'),
            Conjunct(section="sys_liveness", formula="drop_right",
                     source='"drop it in the right bin" (goal)'),
            Conjunct(section="sys_trans", formula="!(drop_right' & !right_gripper)",
                     source="drop_right only with a full right gripper")]
    session, stack = sorting_case(unsat_core=core)
    out = stack.run(session, session.on_utterance(text))
    assert says(out, "error") == [
        "I can't drop it in the right bin: you asked me to hold it in my left hand."]
    assert session.done and session.result.verdict == "unsatisfiable"
    assert not session.result.executed and stack.executed == []


def test_no_to_every_question_ends_in_a_clear_refusal():
    session, stack = stacking_case(ranked=(RED_SEEN, RED_FREE), repairs=())
    stack.run(session, session.on_utterance("Take the red cube"))
    stack.run(session, session.on_utterance("no"))
    out = stack.run(session, session.on_utterance("I will not"))
    # The list was used up: synth was asked again for fresh candidates, without the refused.
    last: SynthRequest = stack.synth.requests[-1]
    assert sorted(last.rejected) == sorted([RED_SEEN.formula, RED_FREE.formula])
    assert session.done and not session.result.executed
    assert says(out, "done") == [
        "I can't guarantee that I can take the red cube unless the red cube remains within "
        "reach, and you said that won't happen (nor would the other thing I asked about), so I "
        "won't start."]
    assert session.result.verdict == "unrealizable"


def test_an_unclear_answer_is_asked_again_once_then_taken_as_no():
    session, stack = sorting_case()
    stack.run(session, session.on_utterance("Pick up the blue block with your right hand"))
    out = stack.run(session, session.on_utterance("hmm, maybe"))
    assert says(out, "prompt") == [
        "Sorry, I need a yes or a no. Will the blue block remain within reach?"]
    assert session.state == "asking"
    out = stack.run(session, session.on_utterance("what is a block"))
    assert "I'll take that as a no." in says(out)
    assert [p.answer for p in session.result.prompts] == ["no"]
    assert session.done and not session.result.executed


def run_with_faults(session: Session, stack: FakeStack, first: list, fault) -> list:
    """Every action of a session whose calls are answered by ``stack``, except those that
    ``fault(call)`` answers itself (it returns the session's reaction, or None)."""
    out, queue = [], list(first)
    while queue:
        action = queue.pop(0)
        out.append(action)
        if isinstance(action, Call):
            reaction = fault(action)
            queue.extend(stack.answer(session, action) if reaction is None else reaction)
    return out


def clocked_sorting_case() -> tuple[Session, FakeStack, list[float]]:
    now = [0.0]
    session, stack = sorting_case()
    session.clock = lambda: now[0]
    return session, stack, now


def test_a_service_that_is_down_is_announced_once_retried_with_backoff_and_resumed():
    session, stack, now = clocked_sorting_case()
    delays = []

    def synth_down_three_times(call):
        if call.service != "synth" or len(delays) == 3:
            return None
        delays.append(call.delay_s)
        now[0] += call.timeout_s
        return session.on_no_reply(call.id)

    out = run_with_faults(session, stack,
                          session.on_utterance("Pick up the blue block with your right hand"),
                          synth_down_three_times)
    assert says(out, "error") == ["I can't reach the planner, trying again."]
    assert "The planner is back; continuing." in says(out, "info")
    assert delays[0] == 0.0 and delays[1] < delays[2]  # backoff grows
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]


def _perception_not_ready_for(seconds: float) -> list:
    """A session whose perception answers "no frame yet" until ``seconds`` have passed."""
    session, stack, now = clocked_sorting_case()

    def not_ready(call):
        now[0] += call.delay_s
        if call.service != "perception" or now[0] >= seconds:
            return None
        return session.on_error(call.id, ErrorReply(code="unavailable",
                                                    message="no camera frame yet",
                                                    service="perception"))

    return run_with_faults(session, stack,
                           session.on_utterance("Pick up the blue block with your right hand"),
                           not_ready)


def test_a_service_not_ready_for_a_moment_is_waited_for_without_a_word():
    out = _perception_not_ready_for(1.0)
    assert says(out, "error") == [] and "The camera is back; continuing." not in says(out, "info")
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]


def test_a_service_not_ready_for_longer_is_announced_and_its_return_too():
    out = _perception_not_ready_for(6.0)
    assert says(out, "error") == ["The camera isn't ready yet, trying again."]
    assert "The camera is back; continuing." in says(out, "info")
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]


def test_a_camera_never_ready_ends_the_session_saying_it_is_not_ready():
    """Perception answers, but never has a usable frame (every frame rejected): not "can't
    reach", which would send the person to look for a network fault."""
    out = _perception_not_ready_for(float("inf"))
    assert says(out, "error") == ["The camera isn't ready yet, trying again.",
                                  "The camera still isn't ready, so I'm stopping this session."]


def test_a_service_down_for_too_long_ends_the_session_with_a_reason():
    session, stack, now = clocked_sorting_case()
    session.limits = Limits(outage_s=10.0)

    def grounder_down(call):
        if call.service != "grounder":
            return None
        now[0] += 4.0
        return session.on_no_reply(call.id)

    out = run_with_faults(session, stack,
                          session.on_utterance("Pick up the blue block with your right hand"),
                          grounder_down)
    assert says(out, "error") == ["I can't reach the grounder, trying again.",
                                  "I still can't reach the grounder, so I'm stopping this session."]
    assert session.done


def test_stale_and_unknown_replies_are_ignored():
    session, stack = sorting_case()
    (call,) = [a for a in session.on_utterance("Pick up the blue block") if isinstance(a, Call)]
    assert session.on_reply(call.id + 100, object()) == []
    assert session.on_no_reply(call.id + 100) == []
    assert session.on_status(RobotStatus(run_id="other", state="done", sim_time=1.0)) == []


def test_what_is_not_heard_while_a_yes_no_question_waits_is_asked_as_yes_or_no():
    session, stack = sorting_case()
    stack.run(session, session.on_utterance("Pick up the blue block with your right hand",
                                            scene="sorting-01"))
    assert session.state == "asking"
    assert says(session.on_utterance("  ")) == [
        "Sorry, I didn't catch that. Please answer yes or no."]
    assert session.state == "asking"


def test_bad_input_gets_a_clear_reply_and_changes_nothing():
    session, stack = sorting_case()
    assert says(session.on_utterance("yes")) == [
        "There is no question to answer yet: tell me what to do first."]
    assert session.state == "new"
    assert says(session.on_utterance("   ")) == ["Sorry, I didn't catch that. Please say it again."]
    actions = session.on_utterance("Pick up the blue block with your right hand")
    assert says(session.on_utterance("no")) == [
        "I haven't asked you anything yet; I'm still working on your instruction."]
    stack.run(session, actions)
    stack.run(session, session.on_utterance("yes"))
    assert says(session.on_utterance("yes")) == [
        "This session is over. Start a new session for a new task."]


def test_garbage_that_the_grounder_cannot_ground_asks_for_the_instruction_again():
    session, stack = sorting_case()
    good = stack.ground
    stack.ground = lambda text: (good if "blue" in text else GroundReply(
        task="sorting", problems=["no verb in 'qwx zzv'"]))
    out = stack.run(session, session.on_utterance("qwx zzv"))
    assert says(out) == ["Sorry. No verb in 'qwx zzv'. "
                         "Please tell me again what to do."]
    assert session.state == "new"
    out = stack.run(session, session.on_utterance("Pick up the blue block with your right hand"))
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]


def test_words_the_grounder_could_not_read_are_said_before_going_on():
    session, stack = sorting_case()
    good = stack.ground
    stack.ground = lambda text: msgspec_replace(good, problems=["I don't know the word 'plz'"])
    out = stack.run(session, session.on_utterance("plz pick up the blue block with your right "
                                                  "hand"))
    assert says(out, "info")[0] == ("I don't know the word 'plz'. I'll go by the rest of what "
                                    "you said.")
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]


def test_with_one_instruction_only_a_misunderstood_one_ends_the_session_saying_why():
    session, stack = sorting_case()
    stack.ground = lambda text: GroundReply(task="sorting", problems=[
        "I don't see a green cube (you said 'the green cube')"])
    out = stack.run(session, session.on_utterance("Pick up the green cube", ask_again=False))
    assert says(out, "error") == ["Sorry. I don't see a green cube (you said 'the green cube')."]
    assert session.done and session.result.verdict is None
    assert session.result.problems == ["I don't see a green cube (you said 'the green cube')"]


def test_a_grounder_refusal_is_not_understood_and_not_implemented_ends_the_session():
    session, stack = sorting_case()
    stack.ground = lambda text: ErrorReply(code="refused", message="I don't see a yellow cube")
    out = stack.run(session, session.on_utterance("pick up the yellow cube"))
    assert "I don't see a yellow cube" in says(out)[0] and session.state == "new"
    stack.ground = lambda text: ErrorReply(code="not_implemented", message="later")
    out = stack.run(session, session.on_utterance("pick up the blue cube"))
    assert says(out, "error") == ["The grounder is not implemented yet, so I can't go on."]
    assert session.done


def test_a_world_changed_before_the_run_is_planned_for_again_and_run():
    session, stack = sorting_case(realizable_with_init=True)
    stack.run_end = ["stale_plan", "done"]
    out = stack.run(session, session.on_utterance("Pick up the blue block with your right hand"))
    assert "The table changed before I could start, so I'm planning again from what I see " \
        "now." in says(out, "info")
    assert [r.run_id for r in stack.executed] == ["s1-1", "s1-2"]
    assert stack.synth.requests[-1].init_state and session.result.task_complete


def test_a_world_that_keeps_changing_ends_the_session_after_two_new_plans():
    session, stack = sorting_case(realizable_with_init=True)
    stack.run_end = "stale_plan"
    out = stack.run(session, session.on_utterance("Pick up the blue block with your right hand"))
    assert len(stack.executed) == 3 and not session.result.task_complete
    assert says(out, "error") == ["The table keeps changing before I can start: the world "
                                  "changed since the plan was made: observed_cube_blue is false."]


def test_a_failed_run_is_reported_with_the_robots_reason():
    session, stack = sorting_case(realizable_with_init=True)
    stack.run_end = "violated"
    out = stack.run(session, session.on_utterance("Pick up the blue block with your right hand"))
    assert says(out, "error") == [
        "I had to stop: something happened that we assumed would not: the lid stayed closed."]
    assert session.result.executed and not session.result.task_complete


def test_no_execute_stops_at_the_controller():
    session, stack = sorting_case(realizable_with_init=True)
    out = stack.run(session, session.on_utterance(
        "Pick up the blue block with your right hand", execute=False))
    assert stack.executed == [] and session.result.controller is not None
    assert says(out, "done") == [
        "I have a plan that guarantees the task. I won't run it, as you asked."]


def test_a_status_that_overtakes_the_execute_reply_is_not_lost():
    session, stack = sorting_case(realizable_with_init=True)
    pending = []
    queue = list(session.on_utterance("Pick up the blue block with your right hand"))
    while queue:
        action = queue.pop(0)
        if isinstance(action, Call) and action.key == keys.EXECUTE:
            pending.append(action)
        elif isinstance(action, Call):
            queue.extend(stack.answer(session, action))
    (execute,) = pending
    assert session.on_status(RobotStatus(run_id=execute.request.run_id, state="done",
                                         sim_time=3.0)) == []
    out = stack.run(session, stack.answer(session, execute))
    assert session.result.task_complete and says(out, "done") == ["Done: the task is complete."]


def test_everything_is_recorded_as_it_happens():
    session, stack = sorting_case()
    out = stack.run(session, session.on_utterance("Pick up the blue block with your right hand"))
    out += stack.run(session, session.on_utterance("yes"))
    assert [r["reason"] for r in records(out, "spec")] == [
        "grounded", "initial state added", "assumption accepted: observed_cube_blue"]
    assert [r["answer"] for r in records(out, "assumption")] == ["pending", "yes"]
    assert len(records(out, "controller")) == 1 and len(records(out, "result")) == 1
    assert [r["text"] for r in records(out, "line")] == [
        line.text for line in session.result.transcript]


def test_a_scene_given_inline_is_loaded_as_it_is_and_only_with_the_first_instruction():
    session, stack = sorting_case()
    scene = load_scene("sorting-01")
    assert says(session.on_utterance("yes", scene="stacking-01")) == [
        "There is no question to answer yet: tell me what to do first."]
    (call,) = [a for a in session.on_utterance("Pick up the blue block", scene=scene)
               if isinstance(a, Call)]
    assert call.key == keys.SCENE and call.request.scene == scene and call.request.name is None


def test_the_world_is_read_again_until_perception_shows_the_loaded_scene_epoch():
    from common.messages import SceneReply, WorldState
    from common.propositions import sensor_valuation
    session, stack = sorting_case()
    scene = load_scene("sorting-01")
    (load,) = [a for a in session.on_utterance("Pick up the blue block", scene="sorting-01")
               if isinstance(a, Call)]
    (world,) = [a for a in session.on_reply(load.id, SceneReply(scene=scene, epoch=3))
                if isinstance(a, Call)]
    stale = WorldState(world=scene, sensors=sensor_valuation(scene), scene_epoch=2)
    (again,) = [a for a in session.on_reply(world.id, stale) if isinstance(a, Call)]
    assert again.key == keys.WORLD and again.delay_s > 0
    fresh = msgspec_replace(stale, scene_epoch=3)
    (ground,) = [a for a in session.on_reply(again.id, fresh) if isinstance(a, Call)]
    assert ground.key == keys.GROUND


def msgspec_replace(struct, **changes):
    import msgspec
    return msgspec.structs.replace(struct, **changes)


def test_after_no_a_stronger_candidate_that_implies_the_refused_one_is_not_asked():
    # []<>(seen & free) implies []<>seen: once "seen" is refused the conjunction cannot hold.
    session, stack = stacking_case(ranked=(RED_SEEN, RED_CLEAR, RED_FREE), repairs=())
    out = stack.run(session, session.on_utterance("Take the red cube"))
    assert says(out, "prompt") == ["Will the red cube remain within reach?"]
    out = stack.run(session, session.on_utterance("no"))
    assert says(out, "prompt") == ["Will you remove the block on top of the red cube?"]
    stack.run(session, session.on_utterance("no"))
    assert [p.assumption.formula for p in session.result.prompts] == [
        RED_SEEN.formula, RED_FREE.formula]


def _session_until(first_call_of: str):
    """A sorting session stopped at its first call to ``first_call_of`` (not answered)."""
    session, stack = sorting_case()
    queue = list(session.on_utterance("Pick up the blue block with your right hand"))
    while queue:
        action = queue.pop(0)
        if isinstance(action, Call):
            if action.service == first_call_of:
                return session, stack, action
            queue.extend(stack.answer(session, action))
    raise AssertionError(f"no call to {first_call_of}")


def test_losing_the_service_a_session_waits_for_ends_it_at_once_with_the_reason():
    session, stack, call = _session_until("synth")
    assert session.on_lost("grounder") == []  # not waited for now: nothing to say
    out = session.on_lost("synth")
    assert says(out, "error") == ["I lost the planner: it stopped responding."]
    assert session.done and session.result.verdict is None and not session.result.executed
    assert session.on_reply(call.id, object()) == []  # its late reply changes nothing


def test_losing_the_robot_or_camera_during_a_run_ends_the_session_but_not_the_grounder():
    for lost, name in (("robot", "robot"), ("perception", "camera")):
        session, stack = sorting_case()
        queue = list(session.on_utterance("Pick up the blue block with your right hand"))
        stack.run(session, queue)
        queue = list(session.on_utterance("yes"))
        while queue:  # up to the run's start; it never ends by itself here
            action = queue.pop(0)
            if isinstance(action, Call):
                queue.extend(stack.answer(session, action))
        assert session.state == "executing"
        assert session.on_lost("grounder") == [] and session.on_lost("synth") == []
        out = session.on_lost(lost)
        assert says(out, "error") == [f"I lost the {name}: it stopped responding."]
        assert session.done and session.result.executed and not session.result.task_complete


# --- a spoken instruction's hypotheses -------------------------------------------------------

SAID = "Pick up the blue block with your right hand"
LEFT = "Pick up the blue block with your left hand"


def spoken_case(reads: dict[str, str | None]):
    """A sorting session whose grounder understands the texts in ``reads`` (a text -> the hand
    it picks the blue block with) and nothing else."""
    spec = paper_spec("sort_pickup_blue")
    fake = FakeSynth(ranked=[BLUE], repairs=[{BLUE.formula}])

    def ground(text: str) -> GroundReply:
        hand = reads.get(text)
        if hand is None:
            return GroundReply(task="sorting", problems=[f"I don't know the word in {text!r}"])
        return grounding("sorting", spec, {"cube_blue_1": "the blue block"},
                         [scope("pickup", hand, "cube_blue_1", f"pickup_{hand}")])
    stack = FakeStack(load_scene("sorting-01"), ground, fake)
    return Session("s-spoken"), stack


def grounded_texts(stack) -> list[str]:
    return [c.request.text for c in stack.calls if c.key == keys.GROUND]


def test_the_best_hypothesis_is_taken_when_the_next_best_means_the_same():
    session, stack = spoken_case({SAID: "right", SAID.lower(): "right"})
    out = stack.run(session, session.on_utterance(SAID, alternatives=[SAID, SAID.lower(),
                                                                      "pick up the blew block"]))
    assert grounded_texts(stack) == [SAID, SAID.lower()]  # two are enough to agree
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]


def test_heard_through_noise_the_best_is_asked_about_unless_the_other_recognizer_agrees():
    session, stack = spoken_case({SAID: "right"})
    out = stack.run(session, session.on_utterance(SAID, alternatives=[
        "pick up the blue lock with your right and"], agree=True))
    assert says(out, "prompt") == [f"Did you say: {SAID}?"]
    out = stack.run(session, session.on_utterance("yes"))
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]
    session, stack = spoken_case({SAID: "right", SAID.lower(): "right"})
    out = stack.run(session, session.on_utterance(SAID, alternatives=[SAID.lower()],
                                                  agree=True))
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]


def test_heard_in_a_noisy_recording_the_instruction_is_said_back_though_both_agree():
    session, stack = spoken_case({SAID: "right", SAID.lower(): "right"})
    out = stack.run(session, session.on_utterance(SAID, alternatives=[SAID.lower()],
                                                  agree=True, read_back=True))
    assert says(out, "prompt") == [f"Did you say: {SAID}?"]
    out = stack.run(session, session.on_utterance("no"))
    assert "Did you say" not in " ".join(says(out, "prompt"))
    assert not any("remain within reach" in p for p in says(out, "prompt"))
    session, stack = spoken_case({SAID: "right", SAID.lower(): "right"})
    stack.run(session, session.on_utterance(SAID, alternatives=[SAID.lower()], agree=True,
                                            read_back=True))
    out = stack.run(session, session.on_utterance("yes"))
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]


def test_a_reading_refused_is_not_said_back_again_when_the_instruction_is_said_again():
    session, stack = spoken_case({SAID: "right", LEFT: "left", LEFT.lower(): "left"})
    noisy = dict(agree=True, read_back=True)
    stack.run(session, session.on_utterance(LEFT, alternatives=[LEFT.lower()], **noisy))
    out = stack.run(session, session.on_utterance("no"))
    assert says(out, "info") == [f"I heard '{LEFT}' — could you say that again?"]
    # misheard the same way again: not asked about again
    out = stack.run(session, session.on_utterance(LEFT, alternatives=[LEFT.lower()], **noisy))
    assert says(out, "prompt") == [] and session.state == "new"
    # ... but what else was heard is
    out = stack.run(session, session.on_utterance(LEFT, alternatives=[SAID], **noisy))
    assert says(out, "prompt") == [f"Did you say: {SAID}?"]
    out = stack.run(session, session.on_utterance("yes"))
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]
    assert session.questions.refused == []   # taken: the next instruction starts afresh


def test_a_reading_asked_about_is_refused_only_by_a_no_not_by_two_unclear_replies():
    """ "Did you say ...?" "Hmm." "Er, what?": the robot moves on, as after a no, but the
    reading was not refused: said again, it is asked about again."""
    session, stack = spoken_case({SAID: "right", LEFT: "left", LEFT.lower(): "left"})
    noisy = dict(agree=True, read_back=True)
    stack.run(session, session.on_utterance(LEFT, alternatives=[LEFT.lower()], **noisy))
    out = stack.run(session, session.on_utterance("hmm"))
    assert says(out, "prompt") == [f"Sorry, I need a yes or a no. Did you say: {LEFT}?"]
    out = stack.run(session, session.on_utterance("er, what do you mean"))
    assert says(out, "info") == [f"I heard '{LEFT}' — could you say that again?"]
    assert session.questions.refused == []
    out = stack.run(session, session.on_utterance(LEFT, alternatives=[LEFT.lower()], **noisy))
    assert says(out, "prompt") == [f"Did you say: {LEFT}?"]


def test_a_lower_hypothesis_that_grounds_is_confirmed_when_the_best_does_not():
    heard = "pick up the blue block with your right and"
    session, stack = spoken_case({SAID: "right"})
    out = stack.run(session, session.on_utterance(heard, alternatives=[
        "pick up the blue lock with your right and", SAID]))
    assert grounded_texts(stack) == [heard, "pick up the blue lock with your right and", SAID]
    assert says(out, "prompt") == [f"Did you say: {SAID}?"]
    assert session.state == "confirming" and session.awaiting_reply
    out = stack.run(session, session.on_utterance("yes"))
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]
    assert session.plan.instruction == SAID


def test_the_best_two_meaning_different_things_are_confirmed_in_turn():
    session, stack = spoken_case({SAID: "right", LEFT: "left"})
    out = stack.run(session, session.on_utterance(LEFT, alternatives=[SAID]))
    assert says(out, "prompt") == [f"Did you say: {LEFT}?"]
    out = stack.run(session, session.on_utterance("no"))
    assert says(out, "prompt") == [f"Did you say: {SAID}?"]
    out = stack.run(session, session.on_utterance("yes"))
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]
    stack.run(session, session.on_utterance("yes"))
    (execute,) = stack.executed
    assert [b.gripper for b in execute.bindings] == ["right"]


def test_no_hypothesis_that_grounds_is_said_back_and_asked_again():
    heard = "pick up the blue lock with your light hand"
    session, stack = spoken_case({})
    out = stack.run(session, session.on_utterance(heard, alternatives=["pick the blue lock"]))
    assert says(out, "info") == [f"I heard '{heard}' — could you say that again?"]
    assert session.state == "new" and session.awaiting_reply
    # A typed instruction is never weighed against others.
    session, stack = spoken_case({SAID: "right"})
    stack.run(session, session.on_utterance(SAID))
    assert grounded_texts(stack) == [SAID]


def test_a_run_that_keeps_reporting_is_watched_on_and_one_that_falls_silent_is_lost():
    from services.dialog.actions import Watch
    session, stack, now = clocked_sorting_case()
    stack.run(session, session.on_utterance("Pick up the blue block with your right hand"))
    queue, watches = list(session.on_utterance("yes")), []
    while queue:  # up to the run's start; it never ends by itself here
        action = queue.pop(0)
        if isinstance(action, Call):
            queue.extend(stack.answer(session, action))
        elif isinstance(action, Watch):
            watches.append(action)
    (watch,) = watches
    for _ in range(10):  # ten minutes of a slow simulation, a status every 30 s
        now[0] += 30.0
        session.on_status(RobotStatus(run_id=watch.run_id, state="running", sim_time=1.0))
        now[0] += 30.0
        (watch,) = session.on_watch_timeout(watch.run_id)
        assert session.state == "executing" and 0 < watch.timeout_s <= 30.0
    now[0] += 61.0
    out = session.on_watch_timeout(watch.run_id)
    assert says(out, "error") == [
        "I lost track of the robot: it sent nothing about the run for 60 s."]
    assert session.done


def test_should_i_of_a_word_it_did_not_know_is_asked_and_a_yes_grounds_the_proposal():
    session, stack = sorting_case()
    good = stack.ground
    asked = GroundReply(task="sorting", proposal="pick up the blue cube", problems=[
        "I don't know what 'zorp' means here. Should I pick up the blue cube?"])
    stack.ground = lambda text: good if text == "pick up the blue cube" else asked
    out = stack.run(session, session.on_utterance("zorp the blue block"))
    assert says(out, "prompt") == [
        "I don't know what 'zorp' means here. Should I pick up the blue cube?"]
    out = stack.run(session, session.on_utterance("yes"))
    assert says(out, "prompt") == ["Will the blue block remain within reach?"]
    # and a no: nothing is done, the instruction is asked for again
    session, stack = sorting_case()
    stack.ground = lambda text: asked
    stack.run(session, session.on_utterance("zorp the blue block"))
    out = stack.run(session, session.on_utterance("no"))
    assert says(out) == ["Sorry. Then I didn't understand what you want. Please tell me again "
                         "what to do."]
    assert session.state == "new"


def test_a_run_the_person_stopped_ends_the_session_as_stopped_never_done():
    from services.dialog.stopping import run_to_stop

    session, stack = sorting_case(realizable_with_init=True)
    assert run_to_stop(session) is None and run_to_stop(None) is None
    stack.run_end = "stopped"
    seen = []
    real_on_status = session.on_status
    session.on_status = lambda status: seen.append(run_to_stop(session)) or real_on_status(status)
    out = stack.run(session, session.on_utterance("Pick up the blue block with your right hand"))
    assert seen == ["s1-1"]   # while it ran, its run was the one to stop
    done = [a for a in out if isinstance(a, Speak) and a.kind == "done"]
    assert len(done) == 1 and done[0].text.startswith("Stopped. I left the arm where it was.")
    assert not any("Done" in text for text in says(out))
    result = session.result
    assert result.stopped and result.executed and not result.task_complete
    assert result.run_id == "s1-1" and run_to_stop(session) is None
