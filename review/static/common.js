// Shared by the review pages: JSON requests, a problem banner, the reviewer's name.
"use strict";

async function api(path, body) {
  const opts = body === undefined ? {} : {
    method: "POST", headers: {"Content-Type": "application/json"}, body: JSON.stringify(body)};
  const response = await fetch(path, opts);
  const data = await response.json().catch(() => ({error: `${path}: HTTP ${response.status}`}));
  if (!response.ok) throw new Error(data.error || `${path}: HTTP ${response.status}`);
  return data;
}

function say(text, kind) {
  const box = document.getElementById("messages");
  const line = document.createElement("div");
  line.className = kind || "problem";
  line.textContent = text;
  box.prepend(line);
  return line;
}

async function reviewerInput() {
  const input = document.getElementById("reviewer");
  const settings = await api("/api/settings");
  input.value = localStorage.getItem("drivelake-reviewer") || settings.reviewer || "";
  input.addEventListener("change", () => localStorage.setItem("drivelake-reviewer", input.value));
  return settings;
}
