// The page: the scene catalogue and the conversation over one WebSocket. Every text that comes
// from a user, a scene or the robot is set with textContent, never parsed as HTML.
const page = document.getElementById("page");
const log = document.getElementById("log");
const choices = document.getElementById("choices");
const form = document.getElementById("say");
const words = document.getElementById("words");
const execute = document.getElementById("execute");
const status = document.getElementById("status");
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

async function showScenes() {
  const box = document.getElementById("scenes");
  const { scenes } = await (await fetch("/api/scenes")).json();
  if (!scenes.some((s) => s.name === scene)) scene = scenes[0]?.name;
  for (const s of scenes) {
    const label = element("label", "scene");
    const input = element("input");
    Object.assign(input, { type: "radio", name: "scene", value: s.name,
                           checked: s.name === scene });
    input.addEventListener("change", () => { scene = s.name; });
    const img = element("img");
    Object.assign(img, { src: `/scenes/${encodeURIComponent(s.name)}.png`, alt: "",
                         loading: "lazy", width: 320, height: 180 });
    label.append(img, input, element("span", "name", s.name), element("span", "what", s.description));
    box.append(label);
  }
}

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

const socket = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws?tab=${encodeURIComponent(page.dataset.tab)}`);
socket.addEventListener("message", (e) => {
  const message = JSON.parse(e.data);
  if (message.type === "said") {
    line(message.kind === "error" ? "robot error" : "robot", message.text);
    asked = message.awaiting_reply;
  } else if (message.type === "question") {
    line("robot", message.text);
    asked = true;
    ask(message);
  } else if (message.type === "finished") {
    line(message.status === 0 ? "robot done" : "robot error",
         message.status === 0 ? `Done. ${message.text}` : `${message.text} ${message.reason}`);
    asked = false;
    setBusy(false, "");
  } else if (message.type === "error") {
    line("error", message.text);
    if (message.idle) setBusy(false, "");
  }
  if (asked) status.textContent = "The robot waits for your answer.";
});
socket.addEventListener("close", () => setBusy(false, "The connection to the server is closed: reload the page."));

function reply(text, shown) {
  choices.replaceChildren();
  line("user", shown ?? text);
  asked = false;
  socket.send(JSON.stringify({ type: "answer", text }));
  status.textContent = "The robot is thinking…";
  words.focus();
}

form.addEventListener("submit", (e) => {
  e.preventDefault();
  const text = words.value.trim();
  if (!text) return;
  words.value = "";
  if (asked) return reply(text);
  if (busy) { status.textContent = "Wait: the robot is still busy with the last instruction."; return; }
  line("user", text);
  setBusy(true, "The robot is thinking…");
  socket.send(JSON.stringify({ type: "instruct", scene, text, execute: execute.checked }));
});

showScenes();
