// The evaluate page: `drivelake evaluate` over the annotations saved so far.
"use strict";

function cell(text) {
  const td = document.createElement("td");
  td.textContent = text ?? "-";
  return td;
}

function table(headers, rows) {
  const t = document.createElement("table");
  const head = t.insertRow();
  for (const h of headers) head.append(Object.assign(document.createElement("th"),
                                                     {textContent: h}));
  for (const r of rows) {
    const tr = t.insertRow();
    for (const c of r) tr.append(c instanceof Node ? c : cell(c));
  }
  return t;
}

async function load() {
  const settings = await api("/api/settings");
  const result = await api("/api/evaluation");
  if (!result.n_truth) {
    say(result.message, "ok");
    document.body.dataset.ready = "1";
    return;
  }
  document.getElementById("table1").append(table(
    result.columns.map((c) => c[1]), result.table1.map((r) => result.columns.map((c) => r[c[0]]))));
  const img = document.getElementById("figure10");
  img.src = `/api/figure10.png?t=${Date.now()}`;
  img.classList.remove("hidden");
  const base = `${location.protocol}//${location.host}`;
  const rows = result.worst.map((w) => {
    let link = w.visit_id ?? "missed";
    if (w.visit_id && settings.recordings) {
      const a = document.createElement("a");
      const rrd = `${base}/rerun/recordings/${encodeURIComponent(w.visit_id)}.rrd`;
      a.href = `/rerun/index.html?url=${encodeURIComponent(rrd)}&hide_welcome_screen&persist=false`;
      a.textContent = w.visit_id;
      a.target = "_blank";
      link = cell("");
      link.append(a);
    }
    return [link, w.drive_id, w.mark_id, w.error_s, `${w.truth_signage} / ${w.estimated_signage ?? "-"}`,
            `${w.truth_maneuver} / ${w.estimated_maneuver ?? "-"}`];
  });
  document.getElementById("worst").append(table(
    ["visit (recording)", "drive", "mark", "error s", "signage truth / est.",
     "manoeuvre truth / est."], rows));
  document.body.dataset.ready = "1";
}
load().catch((err) => say(err.message));
