// The lesson page: wires the websocket to the narrative, controls, 3D view and
// plots. Everything shown comes from the server's `hello`; a reconnect gets a
// new `hello`, which rebuilds the page state from scratch.

import { LessonConnection, lessonSocketUrl } from "./ws.js";
import { RobotViewer } from "./viewer.js";
import { PlotPanel } from "./plots.js";
import { ControlPanel, Transport } from "./controls.js";
import { Narrative } from "./narrative.js";
import { TaskPanel } from "./tasks.js";

// Counters a browser test (or a curious student in the console) can read.
const stats = (window.adaptlab = {
  lessonId: null,
  connected: false,
  hellos: 0,
  framesReceived: 0,
  samplesReceived: 0,
  lastFrame: null,
  acks: [],
  errors: [],
  results: [],
  hints: [],
  diverged: null,
  // points recorded per trail, {"/adaptlab/run/body": n}
  trailPoints: () => Object.fromEntries(viewer.trails.map((t) => [t.body, t.points.length])),
});

// /lessons/{id} -> id; /static/lesson.html?lesson=id also works for debugging.
function lessonIdFromUrl() {
  const query = new URLSearchParams(location.search).get("lesson");
  if (query) return query;
  const parts = location.pathname.split("/").filter(Boolean);
  return parts.length ? decodeURIComponent(parts[parts.length - 1]) : "";
}

const $ = (sel) => document.querySelector(sel);

const banners = {
  connection: $("[data-testid=connection-banner]"),
  diverged: $("[data-testid=diverged-banner]"),
};
const statusArea = $("[data-testid=status]");

function showStatus(text, kind = "info") {
  statusArea.textContent = text;
  statusArea.dataset.kind = kind;
}

function hideDiverged() {
  banners.diverged.hidden = true;
  stats.diverged = null;
}

function showDiverged(msg, runLabel) {
  banners.diverged.querySelector("[data-role=title]").textContent =
    `The simulation of ${runLabel} became unstable at t = ${Number(msg.t).toFixed(msg.t < 1 ? 3 : 2)} s and was paused.`;
  banners.diverged.querySelector("[data-role=message]").textContent = msg.message ?? "";
  banners.diverged.querySelector("[data-role=advice]").textContent = msg.advice ?? "";
  banners.diverged.hidden = false;
  stats.diverged = msg;
}

const lessonId = lessonIdFromUrl();
stats.lessonId = lessonId;
let runLabels = {};

const viewer = new RobotViewer($("[data-testid=viewer]"));
const plots = new PlotPanel($("[data-role=plots]"), $("[data-testid=run-legend]"));
stats.plots = plots;
const send = (msg) => connection.send(msg);
const controls = new ControlPanel($("[data-role=controls]"), send);
const transport = new Transport($("[data-role=transport]"), send, () => {
  // Our own reset: clear at once rather than wait for t to jump back.
  plots.clear();
  hideDiverged();
});
const narrative = new Narrative($("[data-role=narrative]"));
const tasks = new TaskPanel($("[data-role=tasks]"), $("[data-role=student]"), send);
narrative.onShow = (index) => tasks.show(index);

function onHello(msg) {
  stats.hellos += 1;
  stats.hello = msg;
  const lesson = msg.lesson ?? {};
  document.title = `${lesson.title ?? lessonId} — Adaptive Control Lab`;
  $("[data-role=title]").textContent = lesson.title ?? lessonId;
  $("[data-role=summary]").textContent = lesson.summary ?? "";
  runLabels = Object.fromEntries((msg.runs ?? []).map((r) => [r.name, r.label ?? r.name]));
  tasks.build(msg);
  narrative.setSteps(lesson.steps ?? []);
  controls.build(msg);
  plots.build(msg);
  viewer.reframe();
  transport.setState(msg.state);
  transport.setSpeed(msg.speed);
  hideDiverged();
  banners.connection.hidden = true;
  showStatus("Connected.");
}

function onFrame(msg) {
  stats.framesReceived += 1;
  stats.lastFrame = msg;
  viewer.applyVisibility(msg.visible);
  viewer.applyPoses(msg.poses);
  stats.samplesReceived += plots.append(msg.samples);
  transport.setTime(msg.t);
  transport.setState(msg.state);
  transport.setSpeed(msg.speed);
}

// Keep the recent messages for tests, without growing for a whole lesson.
function remember(list, msg) {
  list.push(msg);
  if (list.length > 200) list.splice(0, list.length - 200);
}

function onMessage(msg) {
  switch (msg.type) {
    case "hello":
      onHello(msg);
      break;
    case "scene":
      viewer.applyScene(msg.commands ?? [], msg.trails ?? []);
      break;
    case "frame":
      onFrame(msg);
      break;
    case "ack":
      remember(stats.acks, msg);
      controls.onAck(msg);
      break;
    case "result":
      remember(stats.results, msg);
      tasks.onResult(msg);
      break;
    case "hint":
      remember(stats.hints, msg);
      tasks.onHint(msg);
      break;
    case "error":
      remember(stats.errors, msg);
      if (!tasks.onError(msg) && !controls.onError(msg)) showStatus(`The server refused a request: ${msg.message ?? msg.code}`, "error");
      break;
    case "diverged":
      showDiverged(msg, runLabels[msg.run] ?? msg.run);
      transport.setState("paused");
      break;
    default:
      console.warn("adaptlab: unknown message type", msg.type);
  }
}

const connection = new LessonConnection(lessonSocketUrl(lessonId), {
  onMessage,
  onOpen() {
    stats.connected = true;
  },
  onLost(delayMs) {
    stats.connected = false;
    banners.connection.hidden = false;
    showStatus("Not connected: changes cannot be sent until the connection is back.", "error");
    banners.connection.querySelector("[data-role=detail]").textContent =
      `Next attempt in ${(delayMs / 1000).toFixed(1)} s.`;
  },
});

if (!lessonId) {
  showStatus("No lesson in the address: open a lesson from the catalogue.", "error");
} else {
  connection.connect();
}

$("[data-role=diverged-close]").addEventListener("click", () => {
  banners.diverged.hidden = true;
});
