// The lesson catalogue: GET /api/lessons -> [{id, title, summary, paper}],
// grouped by paper, each linking to its lesson page /lessons/{id}.

const status = document.querySelector("[data-testid=status]");
const root = document.querySelector("[data-testid=catalogue]");

function lessonCard(lesson, progress) {
  const li = document.createElement("li");
  li.className = "lesson-card";
  li.dataset.lesson = lesson.id;
  const a = document.createElement("a");
  a.href = `/lessons/${encodeURIComponent(lesson.id)}`;
  a.textContent = lesson.title ?? lesson.id;
  const h = document.createElement("h3");
  h.append(a);
  const p = document.createElement("p");
  p.textContent = lesson.summary ?? "";
  li.append(h, p);
  const mine = progress?.[lesson.id];
  if (mine && mine.total > 0) {
    const done = document.createElement("p");
    done.className = "lesson-progress";
    done.dataset.testid = "progress";
    done.textContent = `${mine.passed} of ${mine.total} tasks passed`;
    li.append(done);
  }
  // A lesson file with errors is still listed, so the instructor sees it; its
  // page explains what is wrong.
  if (lesson.broken) {
    li.classList.add("broken");
    const warn = document.createElement("p");
    warn.className = "lesson-broken";
    warn.textContent = "This lesson file has errors and cannot run yet.";
    li.append(warn);
  }
  return li;
}

// `paper` is a short string ("000 Selmic & Lewis") or an object with a title.
function paperName(paper) {
  if (paper == null || paper === "") return "Other lessons";
  if (typeof paper === "object") return String(paper.title ?? paper.name ?? paper.id ?? "Other lessons");
  const text = String(paper);
  return /^\d/.test(text) ? `Paper ${text}` : text;
}

async function main() {
  let lessons;
  try {
    const res = await fetch("/api/lessons", { headers: { Accept: "application/json" } });
    if (!res.ok) throw new Error(`the server answered ${res.status} ${res.statusText}`);
    lessons = await res.json();
  } catch (err) {
    status.textContent = `Could not load the lessons: ${err.message}`;
    status.dataset.kind = "error";
    return;
  }
  if (!Array.isArray(lessons) || lessons.length === 0) {
    status.textContent = "No lessons are installed on this server.";
    return;
  }
  // The student's own progress (none before they give their name).
  let me = { student: null, progress: {} };
  try {
    const res = await fetch("/api/me", { headers: { Accept: "application/json" } });
    if (res.ok) me = await res.json();
  } catch {
    // progress is a courtesy: the lessons are still listed
  }
  if (me.student) {
    const who = document.createElement("p");
    who.dataset.testid = "student-name";
    who.textContent = `Working as ${me.student.name}${me.student.class_code ? ` (class ${me.student.class_code})` : ""}.`;
    root.before(who);
  }
  // Group by paper, keeping the server's order inside each group.
  const groups = new Map();
  for (const lesson of lessons) {
    const key = paperName(lesson.paper);
    if (!groups.has(key)) groups.set(key, []);
    groups.get(key).push(lesson);
  }
  for (const [paper, items] of groups) {
    const section = document.createElement("section");
    const h = document.createElement("h2");
    h.textContent = paper;
    const ul = document.createElement("ul");
    ul.className = "lesson-list";
    ul.append(...items.map((lesson) => lessonCard(lesson, me.student ? me.progress : null)));
    section.append(h, ul);
    root.append(section);
  }
  status.textContent = `${lessons.length} lesson${lessons.length === 1 ? "" : "s"}.`;
}

main();
