// The lesson page: wires the websocket to the narrative, controls, 3D view and
// plots. Everything shown comes from the server's `hello`; a reconnect gets a
// new `hello`, which rebuilds the page state from scratch, and the student's own
// control values (settings.js) are asked for again, then the run is reset.

import { LessonConnection, lessonSocketUrl } from "./ws.js";
import { RobotViewer } from "./viewer.js";
import { PlotPanel } from "./plots.js";
import { ControlPanel, Transport, formatValue } from "./controls.js";
import { Narrative } from "./narrative.js";
import { LessonSettings } from "./settings.js";
import { TaskPanel } from "./tasks.js";
import { RunKeeper } from "./runs.js";

// Counters a browser test (or a curious student in the console) can read.
const stats = (window.adaptlab = {
  lessonId: null,
  connected: false,
  hellos: 0,
  scenes: 0, // one after each hello, one after each reset
  framesReceived: 0,
  samplesReceived: 0,
  lastFrame: null,
  acks: [],
  errors: [],
  results: [],
  hints: [],
  diverged: null,
  preparing: null, // the last `preparing` message before the hello (a first start)
  labFull: null, // the `lab_full` refusal, until a session starts
  restored: [], // the `restored` messages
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

function capitalised(text) {
  return text.charAt(0).toUpperCase() + text.slice(1);
}

function showStatus(text, kind = "info") {
  statusArea.textContent = text;
  statusArea.dataset.kind = kind;
}

function hideDiverged() {
  banners.diverged.hidden = true;
  stats.diverged = null;
}

function showDiverged(msg, runLabel) {
  const at = `t = ${Number(msg.t).toFixed(msg.t < 1 ? 3 : 2)} s`;
  // Diverging again within a second of a reset: the settings themselves are unstable.
  banners.diverged.querySelector("[data-role=title]").textContent =
    sinceReset && msg.t < 1
      ? `The simulation of ${runLabel} became unstable right after the reset, at ${at}, and was paused: with these settings it cannot run.`
      : `The simulation of ${runLabel} became unstable at ${at} and was paused.`;
  banners.diverged.querySelector("[data-role=message]").textContent = msg.message ?? "";
  banners.diverged.querySelector("[data-role=advice]").textContent = msg.advice ?? "";
  banners.diverged.hidden = false;
  stats.diverged = msg;
}

const lessonId = lessonIdFromUrl();
stats.lessonId = lessonId;
let runLabels = {};
const settings = new LessonSettings(lessonId);
stats.settings = settings;

// A reset we asked for: the next `scene` is its new run, whose first frame tells
// whether it plays (it does, unless the student had paused). The scene that follows
// a hello is the session's own, not a reset's.
let helloScene = false;
let awaitingScene = false;
let awaitingFrame = false;
let sinceReset = false; // until the new run passes t = 1 s
let resetNote = null; // what to say once the reset is applied
let restoring = new Set(); // controls whose value we just asked for again

const viewer = new RobotViewer($("[data-testid=viewer]"));
const plots = new PlotPanel($("[data-role=plots]"), $("[data-testid=run-legend]"));
stats.plots = plots;
const send = (msg) => connection.send(msg);
const controls = new ControlPanel($("[data-role=controls]"), send);
const transport = new Transport($("[data-role=transport]"), send, {
  onReset() {
    // Our own reset: clear at once rather than wait for t to jump back.
    plots.clear();
    hideDiverged();
    awaitingScene = true;
  },
  onRestore() {
    applySettings(settings.lessonWith(), "The lesson's settings are back; the run starts again from t = 0.");
  },
});
const runs = new RunKeeper($("[data-role=run-files]"), { lessonId, send, status: showStatus });
stats.runs = runs;
// A page opened at /lessons/<id>?run=<rid> (the short link /runs/<rid>) restores it.
let runToOpen = new URLSearchParams(location.search).get("run");
let sessionId = null; // hello.session: a new one after a restart means a lost run
const narrative = new Narrative($("[data-role=narrative]"));
const tasks = new TaskPanel($("[data-role=tasks]"), $("[data-role=student]"), send);
narrative.onShow = (index) => tasks.show(index);
narrative.assumptions = {
  describe: (values) => (settings.differing(values).length ? describeValues(values) : null),
  apply: (values) => applySettings(settings.lessonWith(values), "The step's settings are in use; the run starts again from t = 0."),
};

// "Kv = 40 N m s/rad, Jump nodes per joint = 0": control values in the page's words.
function describeValues(values) {
  return Object.entries(values)
    .filter(([id]) => settings.specs.has(id))
    .map(([id, value]) => {
      const spec = settings.specs.get(id);
      const option = (spec.options ?? []).find((o) => typeof o === "object" && o !== null && o.value === value);
      return `${spec.label ?? id} = ${option?.label ?? formatValue(value, spec.unit)}`;
    })
    .join(", ");
}

// Ask the server for every value of `target` that differs from the one in use, then
// reset (the sets go first: the reset must start the run with all of them), and say
// `note` once the reset is applied.
function applySettings(target, note) {
  const changes = settings.differing(target);
  restoring = new Set(changes.map(([id]) => id));
  for (const [id, value] of changes) controls.apply(id, value);
  resetNote = note;
  if (!transport.requestReset()) resetNote = null;
  return changes.length;
}

function onHello(msg) {
  stats.hellos += 1;
  stats.hello = msg;
  stats.preparing = null; // the page's usual status follows
  stats.labFull = null;
  const lesson = msg.lesson ?? {};
  document.title = `${lesson.title ?? lessonId} — Adaptive Control Lab`;
  $("[data-role=title]").textContent = lesson.title ?? lessonId;
  $("[data-role=summary]").textContent = lesson.summary ?? "";
  runLabels = Object.fromEntries((msg.runs ?? []).map((r) => [r.name, r.label ?? r.name]));
  settings.adopt(msg);
  tasks.build(msg);
  narrative.setSteps(lesson.steps ?? []);
  controls.build(msg);
  plots.build(msg);
  viewer.reframe();
  transport.setState(msg.state);
  transport.setSpeed(msg.speed);
  transport.setDuration(lesson.duration);
  transport.setEnded(false);
  hideDiverged();
  banners.connection.hidden = true;
  showStatus("Connected.");
  awaitingScene = awaitingFrame = false;
  helloScene = true;
  // A new session after another (the server restarted, or the connection was lost):
  // the run the page had is stored and restored, controls and all.
  const previous = sessionId;
  const lostLog = runs.log;
  const lostT = runs.t;
  sessionId = msg.session;
  if (msg.run_log) runs.onLog(msg.run_log);
  if (previous !== null && previous !== msg.session && lostLog) {
    runs.recover(lostLog, lostT, "The server restarted; your run was restored").then((started) => {
      if (!started) reapplySaved();
    });
    return;
  }
  if (runToOpen) {
    const id = runToOpen;
    runToOpen = null;
    if (runs.restore(id, "The linked run was restored")) return;
  }
  reapplySaved();
}

// A reload (or a reconnect) is a new session at the lesson's values: ask for the
// student's own again.
function reapplySaved() {
  const saved = settings.saved();
  if (Object.keys(saved).length) {
    applySettings(saved, `Your settings were restored (${describeValues(saved)}); “Restore lesson settings” goes back to the lesson's.`);
  }
}

function onFrame(msg) {
  stats.framesReceived += 1;
  stats.lastFrame = msg;
  viewer.applyVisibility(msg.visible);
  viewer.applyPoses(msg.poses);
  stats.samplesReceived += plots.append(msg.samples);
  runs.onFrame(msg);
  transport.setTime(msg.t);
  transport.setState(msg.state);
  transport.setSpeed(msg.speed);
  transport.setEnded(msg.ended);
  if (awaitingFrame) {
    // The first frame of the run our reset started.
    awaitingFrame = false;
    const parts = resetNote ? [resetNote] : [];
    resetNote = null;
    if (msg.state === "paused" && !stats.diverged) parts.push("Paused at t = 0, as you had paused the run: press Play to start it.");
    if (parts.length) showStatus(parts.join(" "));
  }
  if (sinceReset && msg.t > 1) sinceReset = false;
}

// Keep the recent messages for tests, without growing for a whole lesson.
function remember(list, msg) {
  list.push(msg);
  if (list.length > 200) list.splice(0, list.length - 200);
}

function onMessage(msg) {
  switch (msg.type) {
    case "preparing":
      // The server compiles this lesson's simulation (its first start on this machine).
      stats.preparing = msg;
      showStatus(`Preparing the simulation: the lab's first start on this computer ` +
        `compiles it, about ${msg.seconds} s more. The lesson starts by itself.`);
      break;
    case "hello":
      onHello(msg);
      break;
    case "scene":
      stats.scenes += 1;
      viewer.applyScene(msg.commands ?? [], msg.trails ?? []);
      if (runs.pending) {
        // The restored run's scene: its samples follow.
        plots.clear();
        hideDiverged();
        awaitingScene = awaitingFrame = helloScene = false;
      } else if (helloScene) {
        helloScene = false;
      } else if (awaitingScene) {
        awaitingScene = false;
        awaitingFrame = true;
        sinceReset = true;
      }
      break;
    case "frame":
      onFrame(msg);
      break;
    case "run_log":
      runs.onLog(msg);
      break;
    case "run_samples":
      stats.samplesReceived += plots.append(msg.samples);
      break;
    case "restored":
      remember(stats.restored, msg);
      runs.onRestored(msg);
      transport.setTime(msg.t);
      break;
    case "ack":
      remember(stats.acks, msg);
      controls.onAck(msg);
      settings.acknowledged(msg.id, msg.value);
      restoring.delete(msg.id);
      narrative.refreshAssumptions();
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
      if (msg.code === "lab_full") {
        // The server is at capacity: it refused this session so the others keep
        // real time. The connection retries by itself (onLost says when).
        stats.labFull = msg;
        showStatus(`${capitalised(msg.message)}.`, "error");
        break;
      }
      if (runs.onError(msg)) break;
      if (!tasks.onError(msg)) {
        const control = controls.onError(msg);
        // A kept value the server refuses now (the lesson changed): not asked for again.
        if (control && restoring.has(control)) settings.forget(control);
        if (!control) showStatus(`The server refused a request: ${msg.message ?? msg.code}`, "error");
      }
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
    if (stats.labFull) {
      showStatus(`${capitalised(stats.labFull.message)}. This page tries again in ` +
        `${(delayMs / 1000).toFixed(0)} s by itself.`, "error");
      return;
    }
    banners.connection.hidden = false;
    showStatus("Not connected: changes cannot be sent until the connection is back.", "error");
    banners.connection.querySelector("[data-role=detail]").textContent =
      `Next attempt in ${(delayMs / 1000).toFixed(1)} s.`;
  },
  onRefused(reason) {
    stats.connected = false;
    showStatus(`This lesson cannot run: ${reason}. Tell your instructor.`, "error");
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
