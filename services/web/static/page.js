import { record } from "./mic.js";

// The page: the scene catalogue and the conversation over one WebSocket. Every text that comes
// from a user, a scene or the robot is set with textContent, never parsed as HTML.
const page = document.getElementById("page");
const log = document.getElementById("log");
const choices = document.getElementById("choices");
const form = document.getElementById("say");
const words = document.getElementById("words");
const execute = document.getElementById("execute");
const status = document.getElementById("status");
const live = document.getElementById("live");
const view = document.getElementById("view");
const progress = document.getElementById("progress");
const after = document.getElementById("after");
const stop = document.getElementById("stop");
const stopping = document.getElementById("stopping");
// What the live view received, for whoever measures it (a test, bench web).
// first/last: the page's clock (ms) at the first and last frame; simFirst/simLast: the run's
// simulated seconds then; seq: the robot's number of the last frame (gaps: frames lost);
// backwards: frames numbered below the one before (another run's frames: never).
window.specrepairLive = { frames: 0, first: null, last: null, simFirst: null, simLast: null,
                          seq: -1, backwards: 0 };
let scene = new URLSearchParams(location.search).get("scene");
let asked = false;   // the robot waits for the user's words
let busy = false;    // a session is under way

function element(tag, className, text) {
  const node = document.createElement(tag);
  if (className) node.className = className;
  if (text !== undefined) node.textContent = text;
  return node;
}

function line(who, text) {
  log.append(element("li", who, text));
  log.lastElementChild.scrollIntoView({ block: "nearest" });
}

// What the robot heard in the last recording, in place of its "(spoken)" (as text, never markup).
function heard(words) {
  const waiting = log.querySelectorAll('li.user[data-spoken="waiting"]');
  const spoken = waiting[waiting.length - 1];
  if (!spoken) return;
  spoken.textContent = words ? `(spoken) ${words}` : "(spoken: nothing heard)";
  spoken.dataset.spoken = "heard";
}

async function showScenes() {
  const box = document.getElementById("scenes");
  const { scenes: all } = await (await fetch("/api/scenes")).json();
  // ?scene=NAME: a fixed table (a study's task for its participant): only that one is shown.
  const fixed = all.filter((s) => s.name === scene);
  if (scene !== null && !fixed.length) {
    status.textContent = `There is no table called “${scene}”: pick one.`;
  }
  const scenes = fixed.length ? fixed : all;
  if (fixed.length) {
    box.before(element("p", "fixed", "Your table for this session:"));
  } else {
    scene = scenes[0]?.name;
  }
  for (const s of scenes) box.append(sceneChoice(s));
}

function sceneChoice(s) {
  {
    const label = element("label", "scene");
    const input = element("input");
    Object.assign(input, { type: "radio", name: "scene", value: s.name,
                           checked: s.name === scene });
    input.addEventListener("change", () => { scene = s.name; });
    const img = element("img");
    if (!s.own) {
      Object.assign(img, { src: `/scenes/${encodeURIComponent(s.name)}.png`, alt: "",
                           loading: "lazy", width: 320, height: 180 });
    }
    label.append(img, input, element("span", "name", s.title ?? s.name),
                 element("span", "what", s.description));
    return label;
  }
}

document.getElementById("upload").addEventListener("change", async (e) => {
  const file = e.target.files[0];
  if (!file) return;
  const reply = await fetch(`/api/upload?tab=${encodeURIComponent(page.dataset.tab)}`,
                            { method: "POST", body: file });
  const answer = await reply.json();
  if (!reply.ok) { status.textContent = answer.error; return; }
  const box = document.getElementById("scenes");
  const choice = sceneChoice({ ...answer, own: true });
  box.prepend(choice);
  choice.querySelector("input").checked = true;
  scene = answer.name;
  status.textContent = `Your scene “${answer.title}” is ready: tell the robot what to do.`;
});

function ask(message) {
  choices.replaceChildren();
  const options = message.which
    ? message.candidates.map((c) => [c.label, c.answer])
    : [["Yes", "yes"], ["No", "no"]];
  for (const [label, answer] of options) {
    const button = element("button", "", label);
    button.type = "button";
    button.addEventListener("click", () => reply(answer, label));
    choices.append(button);
  }
  choices.firstElementChild?.focus();
}

function setBusy(value, text) {
  busy = value;
  status.textContent = text;
}

function binary(data) {
  // A line of JSON, a newline, then bytes: a live frame's JPEG, or the robot's voice.
  const bytes = new Uint8Array(data);
  const end = bytes.indexOf(10);
  if (end < 0) return;
  const head = JSON.parse(new TextDecoder().decode(bytes.subarray(0, end)));
  if (head.type === "frame") showFrame(head, bytes.subarray(end + 1));
  else if (head.type === "voice") speak(bytes.subarray(end + 1));
}

let voice = null;
function speak(wav) {
  // The robot's line spoken: its say WAV, played after the one before it.
  const url = URL.createObjectURL(new Blob([wav], { type: "audio/wav" }));
  const audio = new Audio(url);
  audio.addEventListener("ended", () => URL.revokeObjectURL(url));
  const before = voice;
  voice = audio;
  const play = () => audio.play().catch(() => {});  // no sound allowed yet: the text stays
  if (before && !before.ended && !before.paused) before.addEventListener("ended", play);
  else play();
  window.specrepairVoice = (window.specrepairVoice ?? 0) + 1;
}

function showFrame(head, jpeg) {
  const url = URL.createObjectURL(new Blob([jpeg], { type: "image/jpeg" }));
  const old = view.src;
  view.src = url;
  if (old.startsWith("blob:")) URL.revokeObjectURL(old);
  if (live.hidden) {
    status.textContent = "The robot is carrying it out: watch it below (Esc stops it).";
    stopping.hidden = false;
    stop.disabled = false;
  }
  live.hidden = false;
  const goals = head.goals ? ` · ${head.goals_met} of ${head.goals} goals met` : "";
  progress.textContent = `${head.action} · step ${head.step}${goals} · ${head.elapsed.toFixed(1)} s`;
  const now = performance.now();
  const seen = window.specrepairLive;
  seen.frames += 1;
  seen.first ??= now;
  seen.simFirst ??= head.elapsed;
  seen.last = now;
  seen.simLast = head.elapsed;
  if (head.seq <= seen.seq) seen.backwards += 1;
  seen.seq = head.seq;
}

function outcomeWords(s) {
  if (s.task_complete) return "done";
  if (s.executed) return "run, not finished";
  return s.verdict ?? "not understood";
}

async function showPast() {
  const { sessions } = await (await fetch("/api/sessions")).json();
  const list = document.getElementById("past");
  list.replaceChildren();
  document.getElementById("past-area").hidden = !sessions.length;
  for (const s of sessions) {
    const button = element("button", "", `${s.scene} · ${s.instruction} · ${outcomeWords(s)}`);
    button.type = "button";
    button.append(element("span", "when", new Date(s.at * 1000).toLocaleString()));
    button.addEventListener("click", () => { showFiles(s); after.scrollIntoView(); });
    const item = element("li");
    item.append(button);
    list.append(item);
  }
}

function showFiles(message) {
  after.hidden = false;
  const video = document.getElementById("video");
  video.hidden = !message.video;
  if (message.video) video.src = message.video;
  const report = document.getElementById("report");
  report.hidden = !message.report;
  if (message.report) report.src = message.report;
  const list = document.getElementById("downloads");
  list.replaceChildren();
  for (const file of message.files) {
    const link = element("a", "", file.name);
    Object.assign(link, { href: file.url, download: file.name });
    const item = element("li");
    item.append(link, ` (${Math.max(1, Math.round(file.size / 1024))} kB)`);
    list.append(item);
  }
}

const socket = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws?tab=${encodeURIComponent(page.dataset.tab)}`);
socket.binaryType = "arraybuffer";
socket.addEventListener("message", (e) => {
  if (e.data instanceof ArrayBuffer) return binary(e.data);
  const message = JSON.parse(e.data);
  if (typeof message.heard === "string") heard(message.heard);
  if (message.type === "said") {
    line(message.kind === "error" ? "robot error" : "robot", message.text);
    asked = message.awaiting_reply;
    if (message.place) status.textContent = "Waiting for a robot: you are in line.";
    else if (busy && !asked && /in line/.test(status.textContent)) {
      status.textContent = "The robot is thinking…";
    }
    stop.disabled = false;  // (a stop the robot could not carry out may be asked again)
  } else if (message.type === "question") {
    line("robot", message.text);
    asked = true;
    ask(message);
  } else if (message.type === "finished") {
    // "Done." only for a task carried out ("I have a plan ... I won't run it" is not done)
    const done = !message.complete || /^done\b/i.test(message.text) ? message.text
      : `Done. ${message.text}`;
    if (message.stopped) line("robot stopped", message.text);
    else line(message.status === 0 ? "robot done" : "robot error",
              message.status === 0 ? done : `${message.text} ${message.reason}`);
    stopping.hidden = true;
    asked = false;
    setBusy(false, "");
  } else if (message.type === "files") {
    showFiles(message);
    showPast();
  } else if (message.type === "error") {
    line("error", message.text);
    if (message.idle) setBusy(false, "");
    asked = message.awaiting_reply;  // what was refused never reached the robot
  }
  if (asked) status.textContent = "The robot waits for your answer.";
});
socket.addEventListener("close", () => setBusy(false, "The connection to the server is closed: reload the page."));

function reply(text, shown) {
  choices.replaceChildren();
  line("user", shown ?? text);
  asked = false;
  window.specrepairLive.answered = performance.now();
  socket.send(JSON.stringify({ type: "answer", text }));
  status.textContent = "The robot is thinking…";
  words.focus();
}

// Stop: the button over the live view, or Esc anywhere while the arm moves.
function stopRun() {
  if (stopping.hidden || stop.disabled) return;
  stop.disabled = true;
  socket.send(JSON.stringify({ type: "stop" }));
  status.textContent = "Stopping the robot…";
}
stop.addEventListener("click", stopRun);
document.addEventListener("keydown", (e) => {
  if (e.key === "Escape" && !stopping.hidden && !stop.disabled) {
    e.preventDefault();
    stopRun();
  }
});

function startSession() {
  live.hidden = true;
  after.hidden = true;
  Object.assign(window.specrepairLive, { frames: 0, first: null, last: null, simFirst: null,
                                         simLast: null, seq: -1, backwards: 0, answered: null });
}

// Hold to talk: pressed (pointer, or Space/Enter on the button) records; let go sends.
const talk = document.getElementById("talk");
let recording = null;
async function startTalking() {
  if (recording || (busy && !asked)) return;
  talk.classList.add("on");
  talk.setAttribute("aria-pressed", "true");
  status.textContent = "Listening… let go to send.";
  try {
    recording = record(stopTalking);
    await recording;
  } catch (error) {
    recording = null;
    talk.classList.remove("on");
    talk.setAttribute("aria-pressed", "false");
    status.textContent = `The microphone cannot be used: ${error.message}`;
  }
}
async function stopTalking() {
  if (!recording) return;
  const started = recording;
  recording = null;
  talk.classList.remove("on");
  talk.setAttribute("aria-pressed", "false");
  const wav = await (await started).stop();
  const head = JSON.stringify({ type: "speak", scene, execute: execute.checked });
  const message = new Blob([head, "\n", wav]);
  line("user", "(spoken)");
  log.lastElementChild.dataset.spoken = "waiting";
  if (asked) {
    choices.replaceChildren();
    asked = false;
    window.specrepairLive.answered = performance.now();
  } else {
    startSession();
    setBusy(true, "The robot is listening…");
  }
  socket.send(await message.arrayBuffer());
}
talk.addEventListener("pointerdown", (e) => { e.preventDefault(); startTalking(); });
for (const end of ["pointerup", "pointerleave", "pointercancel"]) {
  talk.addEventListener(end, () => stopTalking());
}
talk.addEventListener("keydown", (e) => {
  if ((e.key === " " || e.key === "Enter") && !e.repeat) { e.preventDefault(); startTalking(); }
});
talk.addEventListener("keyup", (e) => {
  if (e.key === " " || e.key === "Enter") { e.preventDefault(); stopTalking(); }
});

form.addEventListener("submit", (e) => {
  e.preventDefault();
  const text = words.value.trim();
  if (!text) return;
  words.value = "";
  if (asked) return reply(text);
  if (busy) { status.textContent = "Wait: the robot is still busy with the last instruction."; return; }
  line("user", text);
  startSession();
  setBusy(true, "The robot is thinking…");
  socket.send(JSON.stringify({ type: "instruct", scene, text, execute: execute.checked }));
});

showScenes();
showPast();
