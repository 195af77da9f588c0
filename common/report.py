"""The page ``specrepair session --out DIR`` writes as ``report.html``, and the Graphviz text of
its graphs: functions from a ``SessionResult`` to text, no files, no processes (the pictures are
drawn by the function ``session_page`` is given, ``common.graphviz.render_svg`` unless
told otherwise).

The page is one file: its CSS is inline, the pictures of the controller and of each
counter-strategy are SVG inlined in it (drawn by ``dot``, see ``common.graphviz``), and
the run's video and final picture are referenced by their file names, as they sit beside it in
the same directory (a video embedded would make the page as large as the video). Every piece of
text that came from outside (the instruction, the answers, the spec's provenance) is escaped.

A strategy can have up to 50,000 states; a picture of more than ``MAX_DRAWN_STATES`` states or
``MAX_DRAWN_TRANSITIONS`` transitions is not readable (nor quick to lay out), so the page draws
the first ones (a shortest way to each goal, then breadth-first from the initial states) and says
how many it left out; ``controller.dot`` holds the whole controller. When a picture cannot be
drawn (no Graphviz), the page says so in one line where it would be.
"""

from __future__ import annotations

import html
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from urllib.parse import quote as url_quote

from common.messages import SessionResult
from common.slugs_files import parse_structuredslugs
from common.spec import SECTIONS, Conjunct, Spec, SpecError
from common.strategy import (Controller, CounterStrategy, StrategyExcerpt, StrategyState, excerpt,
                             paths_to_goals)
from common.graphviz import NotDrawn, render_svg

MAX_DRAWN_STATES = 20
MAX_DRAWN_TRANSITIONS = 40
# A transition lists every sensor's value up to this many sensors; beyond, those that are on.
MAX_LABEL_SENSORS = 3
VIDEO_SUFFIXES = (".mp4", ".webm")
PICTURE_SUFFIXES = (".png", ".gif", ".jpg")

Strategy = Controller | CounterStrategy | StrategyExcerpt

SECTION_NAMES = {
    "env_init": "the world at the start",
    "sys_init": "the robot at the start",
    "env_trans": "what the world does in a step",
    "sys_trans": "what the robot may do in a step",
    "env_liveness": "what the world does again and again",
    "sys_liveness": "the robot's goals",
}


@dataclass(frozen=True)
class Graph:
    """One picture of the page: its Graphviz text and how much of the strategy it shows, and
    the SVG drawn from it (None when it could not be drawn, ``omitted`` says why)."""

    title: str
    drawing: "Drawing"
    svg: str | None = None
    omitted: str = ""


# --- Graphviz text -----------------------------------------------------------------------

@dataclass(frozen=True)
class Drawing:
    """The Graphviz text of a strategy and how much of the strategy it draws."""

    text: str
    states: int
    total_states: int
    transitions: int
    total_transitions: int


def dot_string(text: str) -> str:
    """``text`` as a quoted Graphviz string: backslashes and quotes escaped, lines as ``\\n``."""
    escaped = text.replace("\\", "\\\\").replace('"', '\\"')
    return '"' + "\\n".join(escaped.splitlines() or [""]) + '"'


def _valuation_lines(values: Mapping[str, bool], names: Sequence[str]) -> list[str]:
    """The sensor values a transition moves to: every one (``name``, ``¬name``) when there are
    at most ``MAX_LABEL_SENSORS``, else the sensors that are on (the others are off)."""
    if len(names) <= MAX_LABEL_SENSORS:
        return [n if values.get(n, False) else f"¬{n}" for n in names]
    on = [n for n in names if values.get(n, False)]
    return on or ["(every sensor off)"]


def _on_outputs(state: StrategyState, names: Sequence[str]) -> list[str]:
    return [n for n in names if state.outputs.get(n, False)]


def strategy_dot(strategy: Strategy, *, kind: str, name: str = "strategy",
                 limit: int | None = MAX_DRAWN_STATES,
                 transition_limit: int | None = MAX_DRAWN_TRANSITIONS,
                 goals: Sequence[str] = ()) -> "Drawing":
    """The Graphviz text of a controller or counter-strategy, with how much of it it draws.
    Each state shows its id and the robot's actions and
    memories that are on in it; each transition the sensor values it moves to (the world's
    move); an arrow from nowhere marks the initial states. In a controller (``kind``
    ``controller``) a state whose move meets a goal has a double border and names the goal
    (``goals``: the spec's goals in order); in a counter-strategy each state names the goal it
    keeps from being met. ``limit`` and ``transition_limit`` None draw every state and every
    transition; else, in a controller, the states and moves of a shortest path from the start
    to each goal first, then the others breadth-first from the initial states, and the
    transitions among them state by state, up to the limits."""
    total = (strategy.total_states if isinstance(strategy, StrategyExcerpt)
             else len(strategy.states))
    paths = paths_to_goals(strategy) if kind == "controller" else []
    if limit is not None and len(strategy.states) > limit:
        strategy = excerpt(strategy, limit, first=[i for path in paths for i in path])
    by_id = {s.id: s for s in strategy.states}
    drawn = len(by_id)
    lines = [f"digraph {dot_string(name)} {{",
             '  graph [rankdir=TB, fontname="Helvetica", fontsize=10, nodesep=0.3, ranksep=0.5];',
             '  node [shape=box, style="rounded,filled", fillcolor="#f4f6fb", fontname="Helvetica",'
             ' fontsize=10];',
             '  edge [fontname="Helvetica", fontsize=9, color="#56607a"];']
    for state in strategy.states:
        label = [f"state {state.id}"]
        on = _on_outputs(state, strategy.outputs)
        label.append(", ".join(on) if on else "(no action)")
        attributes = []
        if kind == "controller" and state.meets_goal >= 0:
            goal = goals[state.meets_goal] if state.meets_goal < len(goals) else ""
            label.append(f"goal {state.meets_goal + 1} met" + (f": {goal}" if goal else ""))
            attributes += ["peripheries=2", 'fillcolor="#dff3e2"', 'color="#1d7a34"']
        if kind == "counterstrategy" and state.blocked_goal >= 0:
            goal = goals[state.blocked_goal] if state.blocked_goal < len(goals) else ""
            label.append(f"keeps goal {state.blocked_goal + 1} from being met"
                         + (f": {goal}" if goal else ""))
            attributes += ['fillcolor="#fbeaea"']
        attributes.insert(0, f"label={dot_string(chr(10).join(label))}")
        lines.append(f"  q{state.id} [{', '.join(attributes)}];")
    for state_id in strategy.initial:
        if state_id in by_id:
            lines.append(f'  start{state_id} [shape=point, width=0.08, label=""];')
            lines.append(f'  start{state_id} -> q{state_id} [label="start"];')
    # The moves along the paths to the goals first, then the others state by state.
    moves = [(a, b) for path in paths for a, b in zip(path, path[1:])]
    moves += [(s.id, b) for s in strategy.states for b in s.successors]
    moves = [(a, b) for a, b in dict.fromkeys(moves) if a in by_id and b in by_id]
    if transition_limit is not None:
        moves = moves[:transition_limit]
    for source, successor in moves:
        label = _valuation_lines(by_id[successor].inputs, strategy.inputs)
        lines.append(f"  q{source} -> q{successor} [label={dot_string(chr(10).join(label))}];")
    transitions = len(moves)
    all_transitions = (strategy.total_transitions if isinstance(strategy, StrategyExcerpt)
                       and strategy.total_transitions else None)
    counted = sum(len(set(s.successors)) for s in strategy.states)
    total_transitions = all_transitions or counted
    if total > drawn or total_transitions > transitions:
        note = f"not drawn: {total - drawn} states, {total_transitions - transitions} transitions"
        lines.append(f"  more [shape=note, fillcolor=\"#fff7d6\", label={dot_string(note)}];")
    lines.append("}")
    return Drawing(text="\n".join(lines) + "\n", states=drawn, total_states=total,
                   transitions=transitions, total_transitions=total_transitions)


def goal_names(spec: Spec | None) -> list[str]:
    """The spec's goals (system livenesses) in order, each in the words it came from."""
    if spec is None:
        return []
    return [phrases_of(c.source)[0] if phrases_of(c.source) else c.formula
            for c in spec.section("sys_liveness")]


# --- provenance --------------------------------------------------------------------------

_QUOTED = re.compile(r'"([^"]+)"')


def phrases_of(source: str) -> list[str]:
    """The phrases of the instruction a conjunct's provenance quotes (the grounder writes each
    in double quotes), in order."""
    return list(dict.fromkeys(m.group(1) for m in _QUOTED.finditer(source)))


def final_spec(result: SessionResult) -> Spec | None:
    """The session's final spec read back with each conjunct's provenance; None without one
    (or when it cannot be read)."""
    if not result.spec.strip():
        return None
    try:
        return parse_structuredslugs(result.spec)
    except SpecError:
        return None


def instruction_of(result: SessionResult) -> str:
    """The instruction: the user's first line of the transcript."""
    return next((t.text for t in result.transcript if t.speaker == "user"), "")


def _mark_phrases(instruction: str, phrases: Sequence[str]) -> str:
    """The instruction, escaped, with every phrase that occurs in it marked."""
    spans: list[tuple[int, int]] = []
    lowered = instruction.lower()
    for phrase in phrases:
        at = lowered.find(phrase.lower())
        if at >= 0 and not any(at < end and start < at + len(phrase) for start, end in spans):
            spans.append((at, at + len(phrase)))
    out, last = [], 0
    for start, end in sorted(spans):
        out.append(html.escape(instruction[last:start]))
        out.append(f"<mark>{html.escape(instruction[start:end])}</mark>")
        last = end
    out.append(html.escape(instruction[last:]))
    return "".join(out)


def _provenance_cell(conjunct: Conjunct, instruction: str) -> str:
    phrases = phrases_of(conjunct.source)
    if not phrases:
        return f'<span class="why">{html.escape(conjunct.source or "(no provenance)")}</span>'
    found = [p for p in phrases if p.lower() in instruction.lower()]
    quoted = " ".join(f'<q class="phrase">{html.escape(p)}</q>' for p in phrases)
    rest = _QUOTED.sub("", conjunct.source).strip(" ;,:")
    note = f' <span class="why">({html.escape(rest)})</span>' if rest else ""
    if not found:
        note += ' <span class="why">(not in the instruction as written)</span>'
    return quoted + note


# --- the page ----------------------------------------------------------------------------

_CSS = """
body { font-family: Helvetica, Arial, sans-serif; margin: 2em auto; max-width: 70em;
       color: #1b1f2a; line-height: 1.4; padding: 0 1em; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 2em; border-bottom: 1px solid #ccd; }
table { border-collapse: collapse; width: 100%; margin: 0.5em 0; }
th, td { border: 1px solid #ccd; padding: 0.3em 0.5em; text-align: left; vertical-align: top; }
th { background: #eef0f6; }
code { font-family: "DejaVu Sans Mono", monospace; font-size: 0.92em; }
ol.transcript { list-style: none; padding: 0; }
ol.transcript li { margin: 0.3em 0; padding: 0.4em 0.7em; border-radius: 0.4em; max-width: 48em; }
li.user { background: #e4efff; margin-left: 8em !important; }
li.robot { background: #f1f1f1; }
.speaker { font-weight: bold; margin-right: 0.5em; }
q.phrase { background: #fff2b3; quotes: "\\201C" "\\201D"; }
mark { background: #fff2b3; }
.why { color: #5a6070; font-size: 0.92em; }
.graph { overflow: auto; max-height: 60em; border: 1px solid #ccd; padding: 0.5em; }
.graph svg { max-width: 100%; height: auto; }
.note { color: #7a4b00; }
.answer-yes { color: #1d7a34; font-weight: bold; } .answer-no { color: #a4161a; font-weight: bold; }
video, img.final { max-width: 100%; border: 1px solid #ccd; }
"""


_LEGEND = (f"Each state shows the robot's actions and memories that are on in it; each arrow "
           f"the sensor values the world moves to (with more than {MAX_LABEL_SENSORS} sensors, "
           f"the sensors that are on; the others are off).")


def _escape(text: object) -> str:
    return html.escape(str(text))


def _graph_html(graph: Graph | None, what: str) -> str:
    if graph is None:
        return f'<p class="note">No {_escape(what)} to draw.</p>'
    parts = []
    if graph.svg is not None:
        parts.append(f'<div class="graph" role="img" aria-label="{_escape(graph.title)}">'
                     f'{graph.svg}</div>')
    else:
        parts.append(f'<p class="note">The {_escape(what)} is not drawn: '
                     f'{_escape(graph.omitted)}.</p>')
    drawing = graph.drawing
    if (drawing.total_states > drawing.states
            or drawing.total_transitions > drawing.transitions):
        parts.append(f'<p class="note">Drawn: {drawing.states} of its {drawing.total_states} '
                     f'states and {drawing.transitions} of its {drawing.total_transitions} '
                     f'transitions (a shortest way to each goal, then breadth-first from the '
                     f'start); the rest are left out to keep the picture readable.</p>')
    return "\n".join(parts)


def _transcript(result: SessionResult) -> str:
    rows = []
    for line in result.transcript:
        who = "you" if line.speaker == "user" else "robot"
        rows.append(f'<li class="{line.speaker}"><span class="speaker">{who}:</span>'
                    f'{_escape(line.text)}</li>')
    return '<ol class="transcript">\n' + "\n".join(rows) + "\n</ol>" if rows \
        else "<p>Nothing was said.</p>"


def _which_questions(result: SessionResult) -> str:
    if not result.clarifications:
        return ""
    rows = [f"<tr><td>{_escape(c.text)}</td><td><q class=\"phrase\">{_escape(c.phrase)}</q></td>"
            f"<td>{_escape(', '.join(c.candidates))}</td><td>{_escape(c.answer or '(none)')}</td>"
            f"<td>{_escape(c.chosen or '—')}</td></tr>" for c in result.clarifications]
    return ("<h3>Which object a phrase means</h3>\n<table class=\"which\"><tr><th>question</th>"
            "<th>phrase</th><th>candidates</th><th>answer</th><th>object chosen</th></tr>\n"
            + "\n".join(rows) + "\n</table>")


def _literals_in_words(literals: Mapping[str, bool]) -> str:
    return " and ".join(n if v else f"not {n}" for n, v in literals.items())


def _questions(result: SessionResult, graphs: Sequence[Graph | None]) -> str:
    parts = [_which_questions(result)]
    if not result.prompts:
        why = (": the task needed no assumption about the world" if result.verdict == "realizable"
               else "")
        parts.append(f"<p>The robot asked no yes/no question{why}.</p>")
    for index, prompt in enumerate(result.prompts):
        graph = graphs[index] if index < len(graphs) else None
        blocked = prompt.assumption.blocked_goal
        parts.append(
            f'<section class="question" id="question-{index + 1}">'
            f"<h3>Question {index + 1}: {_escape(prompt.text)}</h3>\n"
            f'<table><tr><th>assumption it stands for</th><td><code>[]&lt;&gt;('
            f'{_escape(prompt.assumption.formula)})</code>: again and again, '
            f'{_escape(_literals_in_words(prompt.assumption.literals))}</td></tr>\n'
            f"<tr><th>the goal it would unblock</th><td>{_escape(blocked or '(not given)')}"
            f"</td></tr>\n"
            f'<tr><th>answer</th><td class="answer-{_escape(prompt.answer)}">'
            f"{_escape(prompt.answer)}</td></tr></table>\n"
            f"<p>How the world could keep the goal from being met without this assumption "
            f"(the counter-strategy the question was found in). {_LEGEND}</p>\n"
            f"{_graph_html(graph, 'counter-strategy')}</section>")
    return "\n".join(p for p in parts if p)


def _spec(result: SessionResult, spec: Spec | None, instruction: str) -> str:
    if spec is None:
        return "<p>There is no specification: the instruction was not grounded.</p>"
    phrases = [p for c in spec.conjuncts for p in phrases_of(c.source)]
    parts = [f'<p class="instruction">Instruction: {_mark_phrases(instruction, phrases)}</p>',
             "<p>Sensors (the world's): "
             + _escape(", ".join(v.name for v in spec.inputs) or "none")
             + ". Actions and memories (the robot's): "
             + _escape(", ".join(v.name for v in spec.outputs) or "none") + ".</p>",
             '<table class="spec"><tr><th>section</th><th>conjunct</th>'
             "<th>where it came from</th></tr>"]
    for section in SECTIONS:
        for conjunct in spec.section(section):
            parts.append(f'<tr><td>{_escape(SECTION_NAMES[section])}</td>'
                         f"<td><code>{_escape(conjunct.formula)}</code></td>"
                         f"<td>{_provenance_cell(conjunct, instruction)}</td></tr>")
    parts.append("</table>")
    return "\n".join(parts)


def _media(names: Sequence[str]) -> str:
    videos = [n for n in names if n.lower().endswith(VIDEO_SUFFIXES)]
    pictures = [n for n in names if n.lower().endswith(PICTURE_SUFFIXES)]
    if not videos and not pictures:
        return "<p>No video or picture of the run (it was not run, or not recorded).</p>"
    parts = [f'<p><video controls preload="metadata" src="{_escape(url_quote(n))}"></video><br>'
             f"{_escape(n)}</p>" for n in videos]
    parts += [f'<p><img class="final" alt="the world at the end of the run" '
              f'src="{_escape(url_quote(n))}"><br>{_escape(n)}</p>' for n in pictures]
    return "\n".join(parts)


def _outcome(result: SessionResult) -> str:
    if result.problems:
        return "The instruction was not understood: " + _escape("; ".join(result.problems))
    verdict = result.verdict or "no verdict"
    ran = ("carried out, task complete" if result.task_complete else
           "run, task not complete") if result.executed else "not run"
    return f"Verdict: <b>{_escape(verdict)}</b>; {_escape(ran)}."


def build_page(result: SessionResult, *, controller: Graph | None,
               counterstrategies: Sequence[Graph | None] = (),
               media: Sequence[str] = ()) -> str:
    """The whole report of a session as one HTML page. ``controller`` and
    ``counterstrategies`` (one per yes/no question, in order) are the pictures to show,
    ``media`` the file names of the run's video and final picture beside the page."""
    instruction = instruction_of(result)
    spec = final_spec(result)
    title = f"specrepair session {result.session_id}"
    return "\n".join([
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{_escape(title)}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>{_escape(title)}</h1>",
        f'<p class="outcome">{_outcome(result)}</p>',
        '<h2 id="transcript">Transcript</h2>', _transcript(result),
        '<h2 id="questions">Questions and answers</h2>', _questions(result, counterstrategies),
        '<h2 id="spec">The specification, conjunct by conjunct</h2>',
        _spec(result, spec, instruction),
        '<h2 id="controller">The controller</h2>',
        f"<p>{_LEGEND} A double border marks a state the robot enters by meeting one of its "
        "goals.</p>" if controller is not None else "",
        _graph_html(controller, "controller"),
        '<h2 id="run">The run</h2>', _media(media),
        "</body></html>", ""])


def _drawn(title: str, drawing: Drawing | None, draw) -> Graph | None:
    if drawing is None:
        return None
    try:
        return Graph(title=title, drawing=drawing, svg=draw(drawing.text))
    except NotDrawn as exc:
        return Graph(title=title, drawing=drawing, omitted=str(exc))


def session_page(result: SessionResult, *, media: Sequence[str] = (), draw=None) -> str:
    """``build_page`` with the session's graphs drawn by ``draw`` (Graphviz text to an SVG
    element, raising NotDrawn; default ``render_svg``)."""
    draw = draw or render_svg
    controller, counters = session_graphs(result)
    return build_page(
        result, controller=_drawn("the controller", controller, draw),
        counterstrategies=[_drawn(f"the counter-strategy of question {i + 1}", c, draw)
                           for i, c in enumerate(counters)],
        media=media)


def session_graphs(result: SessionResult) -> tuple[Drawing | None, list[Drawing | None]]:
    """The Graphviz text of the session's controller (drawn as the page draws it, capped) and
    of each question's counter-strategy (None where there is none)."""
    goals = goal_names(final_spec(result))
    controller = (strategy_dot(result.controller, kind="controller", name="controller",
                               goals=goals) if result.controller is not None else None)
    counters = [strategy_dot(p.counterstrategy, kind="counterstrategy",
                             name=f"counterstrategy {i + 1}", goals=goals)
                if p.counterstrategy is not None else None
                for i, p in enumerate(result.prompts)]
    return controller, counters


def controller_file(result: SessionResult) -> str | None:
    """``controller.dot``: the Graphviz text of the whole controller, every state drawn."""
    if result.controller is None:
        return None
    return strategy_dot(result.controller, kind="controller", name="controller", limit=None,
                        transition_limit=None, goals=goal_names(final_spec(result))).text
