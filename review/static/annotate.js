// The annotate page: blind, frame-exact entry/exit marking of sampled visits.
"use strict";

const view = {visits: [], current: null, clip: null, frame: 0, entry: null, exit: null,
              timer: null};
const $ = (id) => document.getElementById(id);

function showFrame(frame) {
  const clip = view.clip;
  view.frame = Math.max(clip.start_frame, Math.min(clip.end_frame, frame));
  const i = view.frame - clip.start_frame;
  $("scene").src = `/api/visits/${encodeURIComponent(clip.visit_id)}/scene/${view.frame}.jpg`;
  const cabin = clip.cabin_frames[i];
  if (cabin !== null && cabin !== undefined) {
    $("cabin").src = `/api/visits/${encodeURIComponent(clip.visit_id)}/cabin/${cabin}.jpg`;
  }
  $("slider").value = view.frame;
  $("frameno").textContent = `frame ${view.frame} (${i + 1} of ${clip.cabin_frames.length})`;
  $("frameno").dataset.frame = view.frame;
}

function step(n) { stop(); showFrame(view.frame + n); }
function stop() { clearInterval(view.timer); view.timer = null; $("play").textContent = "Play"; }
function play() {
  if (view.timer) return stop();
  $("play").textContent = "Pause";
  view.timer = setInterval(() => {
    if (view.frame >= view.clip.end_frame) return stop();
    showFrame(view.frame + 1);
  }, 1000 / view.clip.scene_fps);
}

function marks() {
  $("entry").textContent = `entry: ${view.entry ?? "-"}`;
  $("exit").textContent = `exit: ${view.exit ?? "-"}`;
}

function listVisits() {
  const box = $("visits");
  box.innerHTML = "";
  for (const v of view.visits) {
    const b = document.createElement("button");
    b.textContent = `${v.visit_id}${v.done ? " (" + v.done + ")" : ""}`;
    b.className = [v.done || "", v.visit_id === view.current ? "current" : ""].join(" ");
    b.dataset.visitId = v.visit_id;
    b.onclick = () => openVisit(v.visit_id);
    box.append(b);
  }
}

async function openVisit(visitId) {
  stop();
  try {
    view.clip = await api(`/api/visits/${encodeURIComponent(visitId)}`);
  } catch (err) { say(err.message); return; }
  view.current = visitId;
  const saved = view.clip.saved;
  view.entry = saved && saved.entry_frame ? Number(saved.entry_frame) : null;
  view.exit = saved && saved.exit_frame ? Number(saved.exit_frame) : null;
  $("signage").value = (saved && saved.signage) || "";
  $("maneuver").value = (saved && saved.maneuver) || "";
  $("skip-reason").value = (saved && saved.reason) || "";
  $("reveal").innerHTML = "";
  $("title").textContent = `${visitId}: drive ${view.clip.drive_id}, mark ${view.clip.mark_id}`;
  $("slider").min = view.clip.start_frame;
  $("slider").max = view.clip.end_frame;
  $("work").classList.remove("hidden");
  marks();
  showFrame(view.clip.start_frame);
  listVisits();
}

function reveal(result) {
  const est = result.estimate || {};
  const mine = result.saved;
  const rows = ["signage", "maneuver", "entry_frame", "exit_frame"].map((k) =>
    `<tr><th>${k}</th><td>${mine[k] ?? "-"}</td><td>${est[k] ?? "-"}</td></tr>`).join("");
  $("reveal").innerHTML = `<div class="ok" id="saved">saved ${mine.visit_id}</div>
    <table><tr><th></th><th>yours</th><th>estimated</th></tr>${rows}</table>
    <p>entry rule ${est.entry_rule ?? "-"}, exit rule ${est.exit_rule ?? "-"}</p>`;
  const v = view.visits.find((x) => x.visit_id === mine.visit_id);
  if (v) v.done = mine.reason ? "skipped" : "saved";
  view.clip.saved = mine;
  listVisits();
}

async function save(skip) {
  const saved = view.clip.saved;
  const body = {visit_id: view.clip.visit_id, annotator: $("reviewer").value,
                replaces: saved ? saved.annotated_at : null};
  if (skip) {
    body.skip_reason = $("skip-reason").value || "skipped";
  } else {
    Object.assign(body, {entry_frame: view.entry, exit_frame: view.exit,
                         signage: $("signage").value, maneuver: $("maneuver").value});
  }
  try {
    reveal(await api("/api/annotations", body));
  } catch (err) {
    say(err.message).id = "save-error";
  }
}

$("pick").onsubmit = async (e) => {
  e.preventDefault();
  const q = new URLSearchParams({where: $("where").value, per_signage: $("per").value,
                                 seed: $("seed").value});
  try {
    view.visits = (await api(`/api/visits?${q}`)).visits;
  } catch (err) { say(err.message); return; }
  if (!view.visits.length) say("no visits match");
  listVisits();
  document.body.dataset.ready = "1";
};
$("back").onclick = () => step(-1);
$("fwd").onclick = () => step(1);
$("back10").onclick = () => step(-10);
$("fwd10").onclick = () => step(10);
$("play").onclick = play;
$("slider").oninput = () => { stop(); showFrame(Number($("slider").value)); };
$("mark-entry").onclick = () => { view.entry = view.frame; marks(); };
$("mark-exit").onclick = () => { view.exit = view.frame; marks(); };
$("save").onclick = () => save(false);
$("skip").onclick = () => save(true);
$("next").onclick = () => {
  const i = view.visits.findIndex((v) => v.visit_id === view.current);
  const next = view.visits.slice(i + 1).find((v) => !v.done) || view.visits[i + 1];
  if (next) openVisit(next.visit_id);
};
document.addEventListener("keydown", (e) => {
  if (!view.clip || ["INPUT", "SELECT"].includes(e.target.tagName)) return;
  const n = e.shiftKey ? 10 : 1;
  if (e.key === "ArrowRight") step(n);
  else if (e.key === "ArrowLeft") step(-n);
  else if (e.key === " ") { e.preventDefault(); play(); }
  else if (e.key === "e" || e.key === "E") { view.entry = view.frame; marks(); }
  else if (e.key === "x" || e.key === "X") { view.exit = view.frame; marks(); }
  else return;
  e.preventDefault();
});
reviewerInput().catch((err) => say(err.message));
