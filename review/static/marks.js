// The marks page: review proposed marks on the study's own roads and tracks.
"use strict";

const state = {marks: new Map(), revision: null, adding: false, added: 0, pins: new Map()};
const map = L.map("map").setView([0, 0], 2);  // a view before any layer
const KEPT = ["accepted", "moved", "added"];
const EVIDENCE = ["label", "osm_control", "arms", "geometry_class", "control_tags",
                  "road_classes", "n_passes", "osm_node_ids", "reviewed_by", "reviewed_at"];

function pinIcon(decision) {
  return L.divIcon({className: "", iconSize: [14, 14],
                    html: `<div class="pin ${decision}"></div>`});
}

function showDetail(mark) {
  const rows = EVIDENCE.filter((k) => mark[k] !== undefined && mark[k] !== null)
    .map((k) => `<tr><th>${k}</th><td>${String(mark[k])}</td></tr>`).join("");
  const box = document.getElementById("detail");
  box.innerHTML = `<h3>${mark.mark_id}</h3><p>${mark.decision}${mark.reason ?
    " (" + mark.reason + ")" : ""}; ${mark.lat.toFixed(6)}, ${mark.lon.toFixed(6)}</p>
    <table>${rows}</table>
    <p><button class="accept">Accept</button> <button class="reject">Reject</button></p>`;
  box.querySelector(".accept").onclick = () => decide(mark, mark.decision === "added" ?
    "added" : (mark.moved ? "moved" : "accepted"));
  box.querySelector(".reject").onclick = () => {
    const reason = prompt("Why reject this mark?", "not an intersection") || "";
    decide(mark, "rejected", reason);
  };
}

function decide(mark, decision, reason) {
  mark.decision = decision;
  mark.reason = reason;
  state.pins.get(mark.mark_id).setIcon(pinIcon(decision));
  showDetail(mark);
  counts();
}

function counts() {
  const tally = {};
  for (const m of state.marks.values()) tally[m.decision] = (tally[m.decision] || 0) + 1;
  document.getElementById("counts").textContent = Object.entries(tally)
    .map(([k, v]) => `${v} ${k}`).join(", ");
}

function place(mark) {
  const pin = L.marker([mark.lat, mark.lon], {icon: pinIcon(mark.decision), draggable: true,
                                               title: mark.mark_id}).addTo(map);
  pin.getElement().dataset.markId = mark.mark_id;
  pin.on("click", () => showDetail(mark));
  pin.on("dragend", () => {
    const at = pin.getLatLng();
    mark.lat = at.lat;
    mark.lon = at.lng;
    mark.moved = true;
    decide(mark, mark.decision === "added" ? "added" : "moved", mark.reason);
  });
  state.pins.set(mark.mark_id, pin);
}

async function load() {
  await reviewerInput();
  const data = await api("/api/marks");
  for (const problem of data.problems) say(problem);
  state.revision = data.revision;
  document.getElementById("file").textContent = `saves to ${data.file}`;
  L.geoJSON(data.roads, {style: {color: "#999", weight: 2}}).addTo(map);
  const tracks = L.geoJSON(data.tracks, {style: {color: "#2b6cd6", weight: 3, opacity: .7}})
    .addTo(map);
  for (const m of data.imported) {
    L.circleMarker([m.lat, m.lon], {radius: 9, color: "#000", fill: false, weight: 2})
      .bindTooltip(`${m.mark_id} (imported from ${m.source_file})`).addTo(map);
  }
  for (const p of data.proposed) state.marks.set(p.mark_id, {...p, decision: "proposed"});
  for (const m of data.reviewed.marks) {
    state.marks.set(m.mark_id, {...(state.marks.get(m.mark_id) || {}), ...m,
                                moved: m.decision === "moved"});
  }
  for (const r of data.reviewed.rejected) {
    const m = state.marks.get(r.mark_id);
    if (m) Object.assign(m, {decision: "rejected", reason: r.reason});
  }
  const points = [...state.marks.values()].map((m) => [m.lat, m.lon]);
  const bounds = tracks.getBounds().isValid() ? tracks.getBounds() :
    (points.length ? L.latLngBounds(points) : null);
  if (bounds) map.fitBounds(bounds.pad(0.05));
  for (const m of state.marks.values()) place(m);
  counts();
  document.body.dataset.ready = "1";
}

document.getElementById("add").onclick = () => {
  state.adding = true;
  say("click the map where the new mark goes", "ok");
};
map.on("click", (e) => {
  if (!state.adding) return;
  state.adding = false;
  state.added += 1;
  let id = `added_${state.added}`;
  while (state.marks.has(id)) id = `added_${++state.added}`;
  const label = prompt("Label for the new mark (optional)", "") || null;
  const mark = {mark_id: id, lat: e.latlng.lat, lon: e.latlng.lng, decision: "added", label};
  state.marks.set(id, mark);
  place(mark);
  showDetail(mark);
  counts();
});
document.getElementById("save").onclick = async () => {
  const all = [...state.marks.values()];
  const body = {revision: state.revision, reviewer: document.getElementById("reviewer").value,
                marks: all.filter((m) => KEPT.includes(m.decision)),
                rejected: all.filter((m) => m.decision === "rejected")
                  .map((m) => ({mark_id: m.mark_id, reason: m.reason}))};
  try {
    const saved = await api("/api/marks", body);
    state.revision = saved.revision;
    say(`saved ${body.marks.length} mark(s) and ${body.rejected.length} rejection(s) to ` +
        `${saved.file}`, "ok").id = "saved";
  } catch (err) {
    say(err.message).id = "save-error";
  }
};
load().catch((err) => say(err.message));
