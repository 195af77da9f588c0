"""One realistic example of every message type on the bus, for contract tests."""

from __future__ import annotations

import numpy as np

from common import messages as m
from common.grounding import ActionSymbol, GroundingSet, ObjectSymbol, Scope, ScopeSymbol, SensorSymbol, Span
from common.scenes import load_scene
from common.spec import Assumption, Conjunct, Spec, Variable
from common.strategy import Controller, CounterStrategy, StrategyState

WORLD = load_scene("sorting-02")

SPEC = Spec(
    name="pick up blue",
    inputs=[Variable(name="observed_cube_blue", role="sensor")],
    outputs=[Variable(name="pickup_right", role="action"),
             Variable(name="right_gripper", role="memory")],
    conjuncts=[
        Conjunct(section="sys_trans", formula="(!observed_cube_blue' | right_gripper) -> !pickup_right'",
                 source="Pick up the blue cube with your right hand"),
        Conjunct(section="sys_liveness", formula="pickup_right", source="Pick up the blue cube"),
    ])

ASSUMPTION = Assumption(formula="observed_cube_blue", literals={"observed_cube_blue": True},
                        blocked_goal="Pick up the blue cube")

STATES = [
    StrategyState(id=0, inputs={"observed_cube_blue": True},
                  outputs={"pickup_right": False, "right_gripper": False}, goal=0, successors=[1]),
    StrategyState(id=1, inputs={"observed_cube_blue": True},
                  outputs={"pickup_right": True, "right_gripper": False}, goal=0, successors=[1]),
]
CONTROLLER = Controller(inputs=["observed_cube_blue"], outputs=["pickup_right", "right_gripper"],
                        states=STATES, initial=[0], goals=1)
COUNTER = CounterStrategy(inputs=["observed_cube_blue"], outputs=["pickup_right", "right_gripper"],
                          states=[StrategyState(id=0, inputs={"observed_cube_blue": False},
                                                outputs={"pickup_right": False, "right_gripper": False},
                                                blocked_goal=0, successors=[0])],
                          initial=[0])

SCOPE = Scope(action="pickup", gripper="right", object="cube_blue_1")
GROUNDING = GroundingSet(
    objects=[ObjectSymbol(id="cube_blue_1", type="cube", color="blue",
                          span=Span(start=3, end=5, words="blue cube"))],
    scopes=[ScopeSymbol(scope=SCOPE,
                        action=ActionSymbol(type="pickup", proposition="pickup_right",
                                            gripper="right", objects=["cube_blue_1"]),
                        sensors=[SensorSymbol(type="observed", proposition="observed_cube_blue",
                                              objects=["cube_blue_1"])])])


def _frame() -> m.RgbdFrame:
    width, height = 8, 6
    rgb = np.zeros((height, width, 3), np.uint8).tobytes()
    depth = np.full((height, width), 1.2, np.float32).tobytes()
    return m.RgbdFrame(seq=3, sim_time=0.4, width=width, height=height, rgb=rgb, depth=depth,
                       fx=500.0, fy=500.0, cx=4.0, cy=3.0,
                       extrinsics=[1.0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 1.5, 0, 0, 0, 1])


RESULT = m.SessionResult(
    session_id="s-1",
    transcript=[m.TranscriptLine(speaker="user", text="pick up the blue cube"),
                m.TranscriptLine(speaker="robot", text="Will the blue cube remain within reach?")],
    prompts=[m.PromptRecord(text="Will the blue cube remain within reach?", assumption=ASSUMPTION,
                            answer="yes")],
    verdict="realizable", spec="[INPUT]\nobserved_cube_blue\n", executed=True, task_complete=True,
    final_world=WORLD)

# Clarification: "the blue cube" fits two cubes; the robot asks, the user answers.
CLARIFICATION = m.Clarification(
    reason="ambiguous", span=Span(start=6, end=9, words="the blue cube"), kind="blue cube",
    candidates=[m.Candidate(object="cube_blue_1", distinct="on your left",
                            description="the blue cube on your left"),
                m.Candidate(object="cube_blue_2", distinct="on your right",
                            description="the blue cube on your right")])
CHOICE = m.Choice(start=6, end=9, answer="the one on your left",
                  candidates=["cube_blue_1", "cube_blue_2"])
CLARIFYING = {
    "reply": m.GroundReply(task="stacking", clarifications=[CLARIFICATION]),
    "request": m.GroundRequest(text="Put the red cube on the blue cube.", world=WORLD,
                               choices=[CHOICE]),
    "say": m.Say(session_id="s-1", kind="prompt", seq=1, clarification=CLARIFICATION,
                 text="Which blue cube do you mean: the one on your left or the one on your "
                      "right?"),
    "result": m.SessionResult(session_id="s-1", clarifications=[m.ClarificationRecord(
        text="Which blue cube do you mean: the one on your left or the one on your right?",
        phrase="the blue cube", candidates=["cube_blue_1", "cube_blue_2"],
        answer="the one on your left", chosen="cube_blue_1")]),
}

EXAMPLES: dict[type, object] = {
    m.ErrorReply: m.ErrorReply(code="bad_request", message="bad GroundRequest: missing text",
                               service="grounder"),
    m.Utterance: m.Utterance(session_id="s-1", text="Pick up the blue cube", scene="sorting-02",
                             token="k2X2e0fUq3oL1kY9PZ0f3sVv8mWZf1pQ1Cq2hY9dGQ4"),
    m.Say: m.Say(session_id="s-1", kind="prompt", text="Will the blue cube remain within reach?",
                 seq=2, wav=b"RIFF....WAVE", assumption=ASSUMPTION),
    m.SessionResult: RESULT,
    m.GroundRequest: m.GroundRequest(text="Pick up the blue cube with your right hand", world=WORLD),
    m.GroundReply: m.GroundReply(task="sorting", scopes=[SCOPE], formulas=SPEC.conjuncts, spec=SPEC,
                                 spec_text="[INPUT]\nobserved_cube_blue\n", grounding=GROUNDING,
                                 references={"cube_blue_1": "the blue cube"}),
    m.SynthRequest: m.SynthRequest(spec=SPEC, init_state={"observed_cube_blue": True},
                                   rejected=["observed_cube_red"]),
    m.SynthReply: m.SynthReply(verdict="unrealizable", seconds=0.01, counterstrategy=COUNTER,
                               candidates=[ASSUMPTION], core=SPEC.conjuncts[1:]),
    m.WorldQuery: m.WorldQuery(),
    m.WorldState: m.WorldState(world=WORLD, sensors={"observed_cube_blue": True}, sim_time=1.5,
                               frame_seq=7),
    m.RgbdFrame: _frame(),
    m.ExecuteRequest: m.ExecuteRequest(
        run_id="run-1", controller=CONTROLLER,
        bindings=[m.ActionBinding(proposition="pickup_right", primitive="pickup", gripper="right",
                                  object="cube_blue_1")],
        promises=[ASSUMPTION], record=True,
        captions=[m.CaptionLine(speaker="user", text="pick up the blue cube"),
                  m.CaptionLine(speaker="robot", text="Will the blue cube remain within reach?"),
                  m.CaptionLine(speaker="user", text="yes")]),
    m.ExecuteReply: m.ExecuteReply(accepted=True, run_id="run-1"),
    m.StopRequest: m.StopRequest(run_id="run-1", lease="3f9a1c02b7e4-12"),
    m.StopReply: m.StopReply(accepted=False, run_id="run-1", reason="run 'run-1' is over"),
    m.RobotStatus: m.RobotStatus(run_id="run-1", state="running", sim_time=2.0, controller_state=1,
                                 actions_on=["pickup_right"]),
    m.SceneRequest: m.SceneRequest(op="load", name="sorting-02", lease="3f9a1c02b7e4-12"),
    m.LeaseRequest: m.LeaseRequest(lease="3f9a1c02b7e4-12"),
    m.LeaseReply: m.LeaseReply(lease="3f9a1c02b7e4-12"),
    m.CellsRequest: m.CellsRequest(),
    m.CellsReply: m.CellsReply(cells=[
        m.CellState(cell="c1", state="in_use", session="s-1", scene="sorting-02"),
        m.CellState(cell="c2", state="lost", scene="sorting-01")], waiting=1),
    m.CellState: m.CellState(cell="c2", state="free"),
    m.SceneReply: m.SceneReply(scene=WORLD),
    m.RecordingRequest: m.RecordingRequest(run_id="run-1", name="run-1.png", offset=0),
    m.ViewFrame: m.ViewFrame(run_id="web-abc-1", seq=3, elapsed_s=1.5, jpeg=b"\xff\xd8\xff\xd9",
                             action="Now: picking up the red cube", step=4, goals_met=1, goals=2),
    m.RecordingReply: m.RecordingReply(run_id="run-1", name="run-1.png", size=8,
                                       data=b"\x89PNG\r\n\x1a\n"),
}
