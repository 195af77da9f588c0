"""The session report (``specrepair session --out DIR`` writes ``report.html`` and
``controller.dot``): built from real sessions of the dialog's loop against the real grounder and
synth, its content checked, and the page opened in headless Chromium to see that the transcript
and the graphs are on screen."""

from __future__ import annotations

import html
import os
import re
import shutil
import subprocess
from pathlib import Path

import cv2
import msgspec
import numpy as np
import pytest

from common.messages import ClarificationRecord, PromptRecord, SessionResult, TranscriptLine
from common.spec import Assumption
from common.strategy import (EXCERPT_STATES, Controller, StrategyExcerpt, StrategyState,
                             excerpt, paths_to_goals)
from common.graphviz import NotDrawn, render_svg
from common.report import (MAX_DRAWN_STATES, build_page, controller_file, dot_string,
                                 final_spec, phrases_of, session_graphs, session_page,
                                 strategy_dot)
from common.session_files import write_outputs
from common import keys
from common.messages import SceneReply, WorldState
from common.propositions import sensor_valuation
from common.scenes import load_scene
from services.dialog.actions import Call
from services.dialog.loop import Session
from services.grounder.core import ground
from services.synth.service import answer as synth_answer
from tests.test_questions_asked import run_session

HAS_DOT = shutil.which("dot") is not None
needs_dot = pytest.mark.skipif(not HAS_DOT, reason="Graphviz's dot is not installed")


@pytest.fixture(scope="module")
def stacking() -> SessionResult:
    """Two yes/no questions, each from its own counter-strategy, then a controller."""
    return run_session("stacking-03", "Take the red cube and put it on the green cube").result


@pytest.fixture(scope="module")
def sorting() -> SessionResult:
    return run_session("sorting-02", "Pick up the blue cube with your right hand").result


def answered_session(scene_name: str, instruction: str, replies: list[str]) -> SessionResult:
    """A session of the dialog's loop against the real grounder and synth (nothing executed),
    its questions answered with ``replies`` in order."""
    scene = load_scene(scene_name)
    session = Session("report")
    queue = list(session.on_utterance(instruction, scene=scene_name, execute=False))
    replies = list(replies)
    for _ in range(200):
        if session.done:
            return session.result
        if not queue:
            assert session.state in ("asking", "clarifying") and replies, session.state
            queue = list(session.on_utterance(replies.pop(0)))
            continue
        action = queue.pop(0)
        if not isinstance(action, Call):
            continue
        if action.key == keys.SCENE:
            reply = SceneReply(scene=scene)
        elif action.key == keys.WORLD:
            reply = WorldState(world=scene, sensors=sensor_valuation(scene))
        elif action.key == keys.GROUND:
            reply = ground(action.request.text, action.request.world,
                           choices=action.request.choices)
        else:
            assert action.key == keys.SYNTHESIZE, action
            reply = synth_answer(action.request)
        queue += session.on_reply(action.id, reply)
    raise AssertionError("the session did not end")


def no_dot(text: str) -> str:
    raise NotDrawn("Graphviz's dot is not installed (Debian: apt-get install graphviz)")


def sections(page: str, tag: str, cls: str) -> list[str]:
    return re.findall(rf'<{tag} class="{cls}"[^>]*>(.*?)</{tag}>', page, re.S)


# --- content -------------------------------------------------------------------------------

def test_every_conjunct_of_the_final_spec_is_shown_beside_the_phrase_it_came_from(stacking):
    page = session_page(stacking, draw=no_dot)
    spec = final_spec(stacking)
    assert spec is not None and len(spec.conjuncts) >= 10
    rows = re.findall(r"<tr><td>[^<]*</td><td><code>(.*?)</code></td><td>(.*?)</td></tr>",
                      page, re.S)
    shown = [(html.unescape(formula), cell) for formula, cell in rows]
    for conjunct in spec.conjuncts:
        cells = [cell for formula, cell in shown if formula == conjunct.formula]
        assert cells, f"conjunct {conjunct.formula!r} is not on the page"
        for phrase in phrases_of(conjunct.source):
            assert any(f'<q class="phrase">{html.escape(phrase)}</q>' in c for c in cells)
    by_formula = dict(shown)
    assert '<q class="phrase">take the red cube</q>' in by_formula["pickup_right"]
    assert '<q class="phrase">put it on the green cube</q>' in by_formula["stack_right"]
    assert "perceived initial state" in next(c for f, c in shown if f.startswith("observed_"))
    # the phrases are marked in the instruction itself
    assert ("<mark>Take the red cube</mark> and <mark>put it on the green cube</mark>"
            in page)


def test_each_question_is_shown_with_its_assumption_answer_and_counterstrategy(stacking):
    assert len(stacking.prompts) == 2
    assert all(p.counterstrategy is not None for p in stacking.prompts)
    page = session_page(stacking, draw=lambda text: "<svg><!-- drawn --></svg>")
    shown = sections(page, "section", "question")
    assert len(shown) == 2
    for prompt, section in zip(stacking.prompts, shown):
        assert html.escape(prompt.text) in section
        assert f"[]&lt;&gt;({html.escape(prompt.assumption.formula)})" in section
        assert f'<td class="answer-{prompt.answer}">{prompt.answer}</td>' in section
        assert html.escape(prompt.assumption.blocked_goal) in section
        assert "<svg><!-- drawn --></svg>" in section
    assert "red cube remain within reach" in shown[0] and "green cube" in shown[1]


def test_a_which_question_is_shown_with_its_phrase_answer_and_the_object_chosen():
    result = answered_session("sorting-03", "Pick up the blue cube",
                              ["the one on your right", "yes"])
    assert len(result.clarifications) == 1 and result.clarifications[0].chosen
    asked = result.clarifications[0]
    page = session_page(result, draw=no_dot)
    rows = re.findall(r"<tr><td>(.*?)</td><td><q class=\"phrase\">(.*?)</q></td><td>(.*?)</td>"
                      r"<td>(.*?)</td><td>(.*?)</td></tr>", page)
    assert rows == [(html.escape(asked.text), html.escape(asked.phrase),
                     ", ".join(asked.candidates), html.escape(asked.answer), asked.chosen)]
    assert "Which blue cube do you mean" in rows[0][0] and rows[0][3] == "the one on your right"


def test_the_transcript_is_shown_line_by_line_in_order(stacking):
    page = session_page(stacking, draw=no_dot)
    lines = re.findall(r'<li class="(user|robot)"><span class="speaker">[^<]*</span>(.*?)</li>',
                       page)
    assert [(t.speaker, html.escape(t.text)) for t in stacking.transcript] == lines


def test_text_from_users_is_escaped_everywhere():
    hostile = '<script>alert("x")</script> & <img src=x onerror=alert(1)>'
    spec = ("[INPUT]\nobserved_cube_blue\n\n[OUTPUT]\npickup_right\n\n[SYS_LIVENESS]\n"
            f'# source: "{hostile}"\npickup_right\n')
    result = SessionResult(
        session_id="s1", transcript=[TranscriptLine(speaker="user", text=hostile),
                                     TranscriptLine(speaker="robot", text=hostile)],
        prompts=[PromptRecord(text=hostile, answer="no", assumption=Assumption(
            formula="observed_cube_blue", literals={"observed_cube_blue": True},
            blocked_goal=hostile))],
        clarifications=[ClarificationRecord(text=hostile, phrase=hostile, answer=hostile)],
        problems=[hostile], spec=spec, verdict="realizable")
    page = build_page(result, controller=None, media=['a"b<c>.mp4'])
    assert "<script" not in page and "<img src=x" not in page and 'a"b<c>' not in page
    assert page.count(html.escape(hostile)) >= 7
    assert 'src="a%22b%3Cc%3E.mp4"' in page


@needs_dot
def test_text_from_users_is_escaped_in_the_pictures_too():
    controller = Controller(inputs=["a"], outputs=["go"], initial=[0], states=[
        StrategyState(id=0, inputs={"a": True}, outputs={"go": False}, successors=[0],
                      meets_goal=0)])
    hostile = '<script>alert("x")</script> & <b>'
    svg = render_svg(strategy_dot(controller, kind="controller", goals=[hostile]).text)
    assert "<script" not in svg and "<b>" not in svg
    assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt; &amp; &lt;b&gt;" in svg


def test_graphviz_text_is_quoted():
    assert dot_string('say "hi"\\n\nnext') == '"say \\"hi\\"\\\\n\\nnext"'
    goals = ['the "red" cube\\l']
    controller = Controller(inputs=["a"], outputs=["go"], initial=[0], states=[
        StrategyState(id=0, inputs={"a": True}, outputs={"go": False}, successors=[0],
                      meets_goal=0)])
    text = strategy_dot(controller, kind="controller", goals=goals).text
    assert 'goal 1 met: the \\"red\\" cube\\\\l' in text


def test_the_controller_graph_marks_goals_start_and_sensor_values():
    controller = Controller(inputs=["seen"], outputs=["pickup", "holding"], initial=[0], states=[
        StrategyState(id=0, inputs={"seen": True}, outputs={"pickup": False, "holding": False},
                      successors=[1, 2]),
        StrategyState(id=1, inputs={"seen": False}, outputs={"pickup": False, "holding": False},
                      successors=[1, 2]),
        StrategyState(id=2, inputs={"seen": True}, outputs={"pickup": True, "holding": False},
                      successors=[3], meets_goal=-1),
        StrategyState(id=3, inputs={"seen": False}, outputs={"pickup": False, "holding": True},
                      successors=[3], meets_goal=0)])
    drawing = strategy_dot(controller, kind="controller", goals=["pick up the cube"])
    text = drawing.text
    assert (drawing.states, drawing.total_states, drawing.transitions) == (4, 4, 6)
    assert 'start0 -> q0 [label="start"]' in text
    assert re.search(r'q3 \[label="state 3\\nholding\\ngoal 1 met: pick up the cube", '
                     r"peripheries=2", text)
    assert "peripheries" not in re.search(r"q2 \[.*\]", text).group(0)
    assert 'q0 -> q1 [label="¬seen"]' in text and 'q0 -> q2 [label="seen"]' in text
    assert "not drawn" not in text


@needs_dot
def test_the_graphviz_text_draws(stacking):
    controller, counters = session_graphs(stacking)
    for drawing in (controller, *counters):
        svg = render_svg(drawing.text)
        assert svg.startswith("<svg") and svg.endswith("</svg>")
        # a node for every state drawn, a start point for every initial one, one for the rest
        nodes = len(re.findall(r"^  (q|start)\d+ \[", drawing.text, re.M))
        more = drawing.states < drawing.total_states or \
            drawing.transitions < drawing.total_transitions
        assert svg.count('class="node"') == nodes + more
        assert svg.count('class="edge"') == drawing.transitions + drawing.text.count("[label=\"start\"]")


def test_without_dot_the_report_is_written_and_says_why(stacking, monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))  # no dot on it
    with pytest.raises(NotDrawn, match="not installed"):
        render_svg("digraph { a }")
    with pytest.raises(NotDrawn, match="could not be run"):
        render_svg("digraph { a }", dot=str(tmp_path / "missing-dot"))
    write_outputs(stacking, tmp_path, lambda line: None)
    page = (tmp_path / "report.html").read_text()
    assert "<svg" not in page
    assert page.count("is not drawn: Graphviz&#x27;s dot is not installed") == 3
    assert (tmp_path / "controller.dot").read_text() == controller_file(stacking)


@needs_dot
def test_dot_that_fails_is_one_line_not_a_crash():
    with pytest.raises(NotDrawn, match="dot failed with status"):
        render_svg("digraph { this is not graphviz")


def big_controller(n: int) -> Controller:
    """A ring of ``n`` states, each also stepping two ahead, goal met every tenth."""
    return Controller(inputs=[f"s{k}" for k in range(8)], outputs=["act"], initial=[0], states=[
        StrategyState(id=i, inputs={f"s{k}": bool((i >> k) & 1) for k in range(8)},
                      outputs={"act": i % 2 == 0}, successors=[(i + 1) % n, (i + 2) % n],
                      meets_goal=0 if i % 10 == 0 else -1)
        for i in range(n)])


def test_a_big_controller_is_drawn_in_part_and_the_page_says_so(tmp_path):
    controller = big_controller(5_000)
    result = SessionResult(session_id="big", verdict="realizable", controller=controller,
                           transcript=[TranscriptLine(speaker="user", text="do it")])
    drawn_texts: list[str] = []
    page = session_page(result, draw=lambda text: drawn_texts.append(text) or "<svg></svg>")
    assert len(drawn_texts) == 1
    assert len(re.findall(r"^  q\d+ \[", drawn_texts[0], re.M)) == MAX_DRAWN_STATES
    assert f"not drawn: {5_000 - MAX_DRAWN_STATES} states" in drawn_texts[0]
    assert f"Drawn: {MAX_DRAWN_STATES} of its 5000 states" in page
    assert len(page) < 50_000
    whole = controller_file(result)
    assert len(re.findall(r"^  q\d+ \[", whole, re.M)) == 5_000 and "not drawn" not in whole


def test_a_goal_far_from_the_start_is_drawn_with_the_way_to_it():
    """The start fans out to 30 states; the goal is met ten moves down one branch."""
    def state(i: int, successors: list[int], goal: int = -1) -> StrategyState:
        return StrategyState(id=i, inputs={"seen": i % 2 == 0}, outputs={"act": False},
                             successors=successors, meets_goal=goal)
    states = [state(0, list(range(1, 31))), state(1, [31])]
    states += [state(i, [0]) for i in range(2, 31)]
    states += [state(i, [i + 1]) for i in range(31, 39)] + [state(39, [0], goal=0)]
    controller = Controller(inputs=["seen"], outputs=["act"], initial=[0], states=states)
    assert paths_to_goals(controller) == [[0, 1, *range(31, 40)]]
    text = strategy_dot(controller, kind="controller", goals=["the goal"]).text
    drawn = {int(i) for i in re.findall(r"^  q(\d+) \[", text, re.M)}
    assert len(drawn) == MAX_DRAWN_STATES and {0, 1, *range(31, 40)} <= drawn
    assert "q38 -> q39" in text and re.search(r'q39 \[label="[^"]*goal 1 met: the goal"', text)


def test_an_excerpt_keeps_the_first_states_breadth_first_and_counts_the_whole():
    controller = big_controller(100)
    part = excerpt(controller, 5)
    assert [s.id for s in part.states] == [0, 1, 2, 3, 4]
    assert all(set(s.successors) <= {0, 1, 2, 3, 4} for s in part.states)
    assert part.states[3].successors == [4]
    assert (part.total_states, part.total_transitions) == (100, 200)
    # it is a message field: it round-trips and its bound is checked
    decoded = msgspec.json.decode(msgspec.json.encode(part), type=type(part))
    assert decoded == part
    assert len(excerpt(controller, 1_000).states) == EXCERPT_STATES
    whole = msgspec.to_builtins(msgspec.structs.replace(
        part, states=list(controller.states[:EXCERPT_STATES + 1])))
    with pytest.raises(msgspec.ValidationError, match="states"):
        msgspec.convert(whole, type=StrategyExcerpt)


def test_the_run_is_shown_from_its_files_beside_the_page(sorting):
    page = build_page(sorting, controller=None, media=["run.mp4", "final.png"])
    assert '<video controls preload="metadata" src="run.mp4">' in page
    assert 'src="final.png"' in page
    assert "No video" in build_page(sorting, controller=None)


def test_session_out_writes_the_report_and_the_controller_dot(sorting, tmp_path):
    written = write_outputs(sorting, tmp_path, lambda line: None)
    names = {p.name for p in written}
    assert {"report.html", "controller.dot", "controller.json", "transcript.json",
            "spec.structuredslugs"} <= names
    page = (tmp_path / "report.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "Will the blue cube remain within reach?" in page
    dot = (tmp_path / "controller.dot").read_text()
    assert dot.startswith('digraph "controller" {')
    assert len(re.findall(r"^  q\d+ \[", dot, re.M)) == len(sorting.controller.states)


# --- on screen -----------------------------------------------------------------------------

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
WIDTH, HEIGHT = 1200, 5000


def screenshot(page: Path, out: Path, profile: Path) -> np.ndarray:
    """The page as headless Chromium shows it in a WIDTH x HEIGHT window (RGB)."""
    done = subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
         "--no-first-run", f"--user-data-dir={profile}", f"--screenshot={out}",
         f"--window-size={WIDTH},{HEIGHT}", page.as_uri()],
        capture_output=True, timeout=120, check=False)
    image = cv2.imread(str(out))
    assert done.returncode == 0 and image is not None, done.stderr.decode(errors="replace")[-2000:]
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def pixels_of(image: np.ndarray, hex_colour: str, tolerance: int = 4) -> np.ndarray:
    """The (row, column) of every pixel of that colour."""
    colour = np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)])
    close = np.all(np.abs(image.astype(int) - colour) <= tolerance, axis=2)
    return np.argwhere(close)


def dark_pixels(image: np.ndarray, rows: slice) -> int:
    return int(np.count_nonzero(image[rows].max(axis=2) < 100))


@pytest.mark.skipif(CHROMIUM is None and not os.environ.get("SPECREPAIR_REQUIRE_BROWSER"),
                    reason="chromium is not installed (CI installs it)")
def test_the_report_shows_the_transcript_and_the_graphs_in_chromium(stacking, tmp_path):
    assert CHROMIUM is not None, "chromium is required here (SPECREPAIR_REQUIRE_BROWSER)"
    if not HAS_DOT:
        pytest.fail("Graphviz's dot is required to draw the graphs") if os.environ.get(
            "SPECREPAIR_REQUIRE_BROWSER") else pytest.skip("Graphviz's dot is not installed")
    with_graphs, without = tmp_path / "with", tmp_path / "without"
    with_graphs.mkdir(), without.mkdir()
    write_outputs(stacking, with_graphs, lambda line: None)
    (without / "report.html").write_text(session_page(stacking, draw=no_dot))
    shown = screenshot(with_graphs / "report.html", tmp_path / "with.png", tmp_path / "p1")
    bare = screenshot(without / "report.html", tmp_path / "without.png", tmp_path / "p2")

    # The transcript: one bubble per user line (its background), text in them, near the top.
    for image in (shown, bare):
        bubbles = pixels_of(image, "#e4efff")
        assert len(bubbles) > 3 * 20_000, "no transcript bubbles of the user's lines"
        user_rows = np.unique(bubbles[:, 0])
        assert user_rows.min() < 600
        assert dark_pixels(image, slice(user_rows.min(), user_rows.max())) > 2_000

    # The graphs: the counter-strategies' states (their fill) and the controller's goal states
    # are on screen with the graphs, and nowhere without them.
    for fill in ("#fbeaea", "#dff3e2"):
        assert len(pixels_of(shown, fill)) > 1_000, f"no graph node filled {fill} on screen"
        assert len(pixels_of(bare, fill)) == 0
    # the graphs are drawn below the transcript
    assert pixels_of(shown, "#fbeaea")[:, 0].min() > np.unique(
        pixels_of(shown, "#e4efff")[:, 0]).max()
    # without them, one line says why where each would be
    assert "is not drawn: Graphviz" in (without / "report.html").read_text()
