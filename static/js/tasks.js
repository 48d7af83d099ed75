// The exercises of a lesson page: the tasks of the step on screen, the student's
// name, their variant, and the server's verdicts. The page never grades: "Check",
// "Submit" and "Show hint" send a request, and only the server's `result` and `hint`
// messages change what is shown (docs/architecture.md, "Exercises").

import { renderMarkdown } from "./narrative.js";

function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs)) {
    if (key === "class") node.className = value;
    else if (key === "text") node.textContent = value;
    else node.setAttribute(key, value);
  }
  node.append(...children);
  return node;
}

export class TaskPanel {
  constructor(root, studentBox, send) {
    this.root = root;
    this.studentBox = studentBox;
    this.send = send;
    this.tasks = {}; // id -> public task + standing, from hello.exercise
    this.byStep = []; // step index -> [task ids]
    this.step = 0;
    this.lastText = {}; // id -> last verdict text, kept across step changes
  }

  // hello: the lesson's steps list their tasks; hello.exercise the student's standing.
  build(hello) {
    const exercise = hello.exercise ?? { tasks: {}, student: null, saved: false, variant: [] };
    this.tasks = exercise.tasks ?? {};
    this.byStep = (hello.lesson?.steps ?? []).map((s) => (s.tasks ?? []).map((t) => t.id));
    this.renderStudent(exercise);
    this.show(this.step);
  }

  renderStudent(exercise) {
    const box = this.studentBox;
    box.replaceChildren();
    const total = Object.keys(this.tasks).length;
    if (!total) {
      box.hidden = true;
      return;
    }
    box.hidden = false;
    if (exercise.student) {
      box.append(el("p", { "data-testid": "student-name", text: `Working as ${exercise.student}: your results are saved.` }));
    } else {
      box.append(
        el("p", { text: "Enter your name to keep your results (no password)." }),
        this.joinForm(),
      );
    }
    if (exercise.variant?.length) {
      const items = exercise.variant.map((v) => `${v.label} = ${formatNumber(v.value)} ${v.unit ?? ""}`.trim());
      box.append(el("p", { "data-testid": "variant", text: `Your variant: ${items.join(", ")}.` }));
    }
  }

  joinForm() {
    const name = el("input", { type: "text", name: "display_name", maxlength: "60", required: "", "aria-label": "Your name", placeholder: "Your name" });
    const code = el("input", { type: "text", name: "class_code", maxlength: "32", "aria-label": "Class code (optional)", placeholder: "Class code (optional)" });
    const message = el("span", { class: "task-verdict", role: "status" });
    const form = el("form", { class: "join-form", "data-testid": "join-form" }, name, code, el("button", { type: "submit", text: "Save my name" }), message);
    form.addEventListener("submit", async (event) => {
      event.preventDefault();
      const res = await fetch("/api/me", {
        method: "POST",
        headers: { "Content-Type": "application/json" },
        body: JSON.stringify({ display_name: name.value, class_code: code.value || null }),
      });
      if (!res.ok) {
        const body = await res.json().catch(() => ({}));
        message.textContent = body.detail ?? `the server answered ${res.status}`;
        return;
      }
      await res.json(); // read it all: a reload mid-body would abort the request
      // The next session is the student's: reload to get their variant and progress.
      location.reload();
    });
    return form;
  }

  show(stepIndex) {
    this.step = stepIndex;
    this.root.replaceChildren();
    const ids = this.byStep[stepIndex] ?? [];
    for (const id of ids) {
      const task = this.tasks[id];
      if (task) this.root.append(this.card(task));
    }
    this.root.hidden = ids.length === 0;
  }

  card(task) {
    const card = el("article", { class: "task", "data-task": task.id, "data-testid": `task-${task.id}` });
    const badge = el("span", { class: "task-badge", "data-role": "badge" });
    const head = el("header", {}, el("strong", { text: `Task (${task.points} pt${task.points === 1 ? "" : "s"})` }), badge);
    const prompt = el("div", { class: "task-prompt" });
    prompt.innerHTML = renderMarkdown(task.prompt); // written by the instructor
    card.append(head, prompt);
    if (task.broken) {
      card.append(el("p", { class: "task-verdict fail", text: `This task is broken: ${task.broken}` }));
      return card;
    }
    card.append(this.answerArea(task));
    const verdict = el("p", { class: "task-verdict", "data-role": "verdict", role: "status", "aria-live": "polite" });
    verdict.textContent = this.lastText[task.id] ?? "";
    const hints = el("div", { class: "task-hints", "data-role": "hints" });
    card.append(verdict, hints);
    this.refresh(card, task);
    return card;
  }

  answerArea(task) {
    const area = el("div", { class: "task-answer" });
    if (task.kind === "goal") {
      const button = el("button", { type: "button", "data-role": "check", text: "Check my run" });
      button.addEventListener("click", () => this.send({ type: "check", task: task.id }));
      area.append(button);
    } else if (task.kind === "predict") {
      const input = el("input", { type: "number", step: "any", "data-role": "value", "aria-label": "Your prediction" });
      const button = el("button", { type: "button", "data-role": "submit", text: "Submit prediction" });
      button.addEventListener("click", () => {
        const value = Number(input.value);
        if (input.value === "" || !Number.isFinite(value)) return;
        this.send({ type: "answer", task: task.id, value });
      });
      area.append(input, el("span", { text: ` ${task.unit ?? ""} ` }), button);
    } else if (task.kind === "choice") {
      const type = task.multiple ? "checkbox" : "radio";
      for (const option of task.options ?? []) {
        const input = el("input", { type, name: `choice-${task.id}`, value: option.id });
        const text = el("span");
        text.innerHTML = renderMarkdown(option.text);
        area.append(el("label", { class: "task-option" }, input, text));
      }
      const button = el("button", { type: "button", "data-role": "submit", text: "Submit answer" });
      button.addEventListener("click", () => {
        const choice = [...area.querySelectorAll("input:checked")].map((i) => i.value);
        if (choice.length) this.send({ type: "answer", task: task.id, choice });
      });
      area.append(button);
    }
    return area;
  }

  // Badge, answers left and the hint button of one card from the task's standing.
  refresh(card, task) {
    const badge = card.querySelector("[data-role=badge]");
    badge.textContent = task.passed ? "passed ✓" : "not passed yet";
    badge.dataset.passed = String(Boolean(task.passed));
    const submit = card.querySelector("[data-role=submit]");
    if (submit && task.answers_left !== undefined) {
      submit.disabled = task.answers_left <= 0;
      submit.title = `${task.answers_left} answer${task.answers_left === 1 ? "" : "s"} left`;
    }
    const hints = card.querySelector("[data-role=hints]");
    if (!hints) return;
    hints.replaceChildren();
    (task.hints ?? []).forEach((text, i) => {
      const item = el("div", { class: "task-hint", "data-testid": "hint" });
      item.innerHTML = `<strong>Hint ${i + 1}:</strong> ${renderMarkdown(text)}`;
      hints.append(item);
    });
    const left = (task.hints_total ?? 0) - (task.hints?.length ?? 0);
    if (left > 0) {
      const button = el("button", { type: "button", "data-role": "hint", text: `Show a hint (${left} left)` });
      button.disabled = !task.hints_available;
      if (!task.hints_available) button.title = "a hint unlocks after a failed check";
      button.addEventListener("click", () => this.send({ type: "hint", task: task.id }));
      hints.append(button);
    }
  }

  cardOf(id) {
    return this.root.querySelector(`[data-task="${CSS.escape(id)}"]`);
  }

  onResult(msg) {
    const task = this.tasks[msg.task];
    if (!task) return;
    task.passed = msg.best;
    task.hints_available = msg.hints_available;
    if (msg.answers_left !== undefined) task.answers_left = msg.answers_left;
    const who = msg.auto ? "Checked by the server at the end of the window: " : "";
    const mark = msg.passed ? "Passed. " : msg.measured === false ? "" : "Not yet. ";
    const saved = msg.saved ? "" : " (not saved: enter your name above)";
    this.lastText[msg.task] = `${who}${mark}${msg.text}${saved}`;
    const card = this.cardOf(msg.task);
    if (!card) return;
    const verdict = card.querySelector("[data-role=verdict]");
    verdict.textContent = this.lastText[msg.task];
    verdict.className = `task-verdict ${msg.passed ? "pass" : "fail"}`;
    this.refresh(card, task);
  }

  onHint(msg) {
    const task = this.tasks[msg.task];
    if (!task) return;
    task.hints = [...(task.hints ?? []), msg.text];
    task.hints_available = msg.available;
    const card = this.cardOf(msg.task);
    if (card) this.refresh(card, task);
  }

  // A refused request about a task (a hint still locked, no answers left).
  onError(msg) {
    if (msg.where !== "task" && !["unknown_task", "task_refused"].includes(msg.code)) return false;
    const card = this.root.querySelector(".task");
    const target = [...this.root.querySelectorAll(".task")].find((c) => msg.message.includes(c.dataset.task)) ?? card;
    if (!target) return false;
    const verdict = target.querySelector("[data-role=verdict]");
    if (verdict) verdict.textContent = msg.message;
    return true;
  }
}

function formatNumber(value) {
  return Number(value).toPrecision(3).replace(/\.?0+$/, "");
}
