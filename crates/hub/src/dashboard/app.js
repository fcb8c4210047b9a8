// CAIR dashboard: the sessions of this Hub, and one session live or replayed.
// Everything shown is computed from the session log's records (past turns from the log,
// new ones from the Hub's Server-Sent Events), so live and replay agree.
"use strict";

const TEXT = {
  en: {
    title: "CAIR — conversation dashboard", sessions: "Sessions", language: "Language",
    session: "Session", policy: "Policy", started: "Started", turns: "Turns", live: "live",
    download_log: "Download log", download_figure: "Download figure", turn: "Turn",
    follow: "follow live", participants: "Participants", name: "Name",
    speaking_time: "Speaking time (s)", words: "Words", last_spoke: "Last spoke",
    community: "Community", enrolled: "Voice enrolled", communities: "Communities",
    curves: "Speaking-time error and communities per turn", yes: "yes", no: "no", never: "never",
    turns_ago: (n) => (n === 0 ? "this turn" : `${n} turn${n === 1 ? "" : "s"} ago`),
    window: (m) => `window ${m} s`, addressed: "Addressed", nobody: "nobody in particular",
    reason_B: "lowest D = γ1·T + γ2·W in the window", reason_C: "outside the last speaker's community",
    reason_N: "answers whoever spoke", reason_repeat: "asks the unanswered question again",
    robot: "Robot", no_sessions: "No session yet.", error_st: "speaking-time error (s)",
    error_nc: "communities",
  },
  it: {
    title: "CAIR — cruscotto della conversazione", sessions: "Sessioni", language: "Lingua",
    session: "Sessione", policy: "Politica", started: "Inizio", turns: "Turni", live: "in diretta",
    download_log: "Scarica il log", download_figure: "Scarica la figura", turn: "Turno",
    follow: "segui in diretta", participants: "Partecipanti", name: "Nome",
    speaking_time: "Tempo di parola (s)", words: "Parole", last_spoke: "Ultimo intervento",
    community: "Comunità", enrolled: "Voce registrata", communities: "Comunità",
    curves: "Errore sul tempo di parola e comunità per turno", yes: "sì", no: "no", never: "mai",
    turns_ago: (n) => (n === 0 ? "in questo turno" : `${n} turn${n === 1 ? "o" : "i"} fa`),
    window: (m) => `finestra ${m} s`, addressed: "Si rivolge a", nobody: "nessuno in particolare",
    reason_B: "D = γ1·T + γ2·W più basso nella finestra", reason_C: "fuori dalla comunità di chi ha parlato",
    reason_N: "risponde a chi ha parlato", reason_repeat: "ripete la domanda senza risposta",
    robot: "Robot", no_sessions: "Ancora nessuna sessione.", error_st: "errore tempo di parola (s)",
    error_nc: "comunità",
  },
};
const COLORS = ["#1f6feb", "#d1242f", "#2da44e", "#bf8700", "#8250df", "#e16f24", "#1b7c83", "#cf222e"];

const params = new URLSearchParams(location.search);
let lang = params.get("lang") || (navigator.language || "en").slice(0, 2);
if (!TEXT[lang]) lang = "en";
const t = (key, ...args) => {
  const v = TEXT[lang][key];
  return typeof v === "function" ? v(...args) : v;
};
const $ = (id) => document.getElementById(id);
const svgNs = "http://www.w3.org/2000/svg";

const view = { id: null, start: null, turns: [], shown: 0, profiles: {} };

function applyText() {
  document.documentElement.lang = lang;
  $("lang").value = lang;
  document.querySelectorAll("[data-i18n]").forEach((el) => { el.textContent = t(el.dataset.i18n); });
}

function showError(message) {
  $("error").hidden = false;
  $("error").textContent = message;
}

async function getJson(url) {
  const response = await fetch(url, { headers: { Accept: "application/json" } });
  const body = await response.json();
  if (!response.ok) throw new Error(body.detail || response.statusText);
  return body;
}

async function listSessions() {
  $("list").hidden = false;
  const sessions = await getJson("dashboard/api/sessions");
  const body = $("sessions").querySelector("tbody");
  body.replaceChildren();
  if (sessions.length === 0) {
    const row = body.insertRow();
    row.insertCell().textContent = t("no_sessions");
  }
  for (const s of sessions) {
    const row = body.insertRow();
    row.className = "session";
    row.dataset.sessionId = s.session_id;
    const link = document.createElement("a");
    link.href = `dashboard?session=${encodeURIComponent(s.session_id)}&lang=${lang}`;
    link.textContent = s.session_id.slice(0, 8);
    row.insertCell().append(link);
    row.insertCell().textContent = s.policy || "";
    row.insertCell().textContent = s.started_at || (s.simulated ? "simulated" : "");
    row.insertCell().textContent = s.turns;
  }
}

function addRecords(records) {
  for (const r of records) {
    if (r.kind === "session_start") view.start = r;
    else if (r.kind === "turn" && !view.turns.some((x) => x.turn === r.turn)) view.turns.push(r);
  }
  view.turns.sort((a, b) => a.turn - b.turn);
  const slider = $("slider");
  slider.max = Math.max(1, view.turns.length);
  $("turn-count").textContent = view.turns.length;
  if ($("follow").checked || view.shown === 0) {
    slider.value = view.turns.length;
    render(view.turns.length);
  }
}

async function openSession(id) {
  view.id = id;
  $("view").hidden = false;
  $("session-id").textContent = id;
  $("download-log").href = `dashboard/api/sessions/${encodeURIComponent(id)}/log`;
  try {
    const session = await getJson(`dashboard/api/sessions/${encodeURIComponent(id)}`);
    view.profiles = session.profiles || {};
    addRecords(session.records);
  } catch (e) {
    // A session with no logged turn yet: the live feed fills it.
  }
  const events = new EventSource(`dashboard/api/sessions/${encodeURIComponent(id)}/live`);
  events.addEventListener("open", async () => {
    // Turns logged between the first read and the subscription come from the log again.
    try {
      addRecords((await getJson(`dashboard/api/sessions/${encodeURIComponent(id)}`)).records);
    } catch (e) { /* nothing logged yet */ }
    $("live-badge").hidden = false;
  });
  events.addEventListener("error", () => { $("live-badge").hidden = true; });
  events.addEventListener("turn", (e) => addRecords(JSON.parse(e.data).records));
  events.addEventListener("lagged", async () => {
    const session = await getJson(`dashboard/api/sessions/${encodeURIComponent(id)}`);
    addRecords(session.records);
  });
  $("slider").addEventListener("input", (e) => {
    $("follow").checked = Number(e.target.value) === view.turns.length;
    render(Number(e.target.value));
  });
}

function speakerName(id) {
  const profile = view.profiles[id];
  if (profile && profile.name) return profile.name;
  const known = view.start && view.start.speakers.find((s) => s.profile_id === id);
  return (known && known.name) || id.slice(0, 8);
}

// Who follows whom up to turn k: consecutive pieces within a turn, and the last piece of
// a turn to the first of the next; the generic speaker breaks the chain.
function transitions(k, ids) {
  const index = new Map(ids.map((id, i) => [id, i]));
  const counts = ids.map(() => ids.map(() => 0));
  let previous = null;
  for (const turn of view.turns.slice(0, k)) {
    for (const piece of turn.pieces) {
      const i = index.has(piece.profile_id) ? index.get(piece.profile_id) : null;
      if (previous !== null && i !== null && previous !== i) counts[previous][i] += 1;
      previous = i;
    }
  }
  return counts;
}

function reason(record, previous) {
  if (!record.addressed_speaker) return t("nobody");
  if (previous && previous.addressed_speaker === record.addressed_speaker &&
      !record.pieces.some((p) => p.profile_id === record.addressed_speaker)) {
    return t("reason_repeat");
  }
  const family = (record.policy || "N").charAt(0);
  return t(family === "B" ? "reason_B" : family === "C" ? "reason_C" : "reason_N");
}

function render(k) {
  view.shown = k;
  $("turn-number").textContent = k;
  const record = view.turns[k - 1];
  if (!record) return;
  const start = view.start || {};
  $("policy").textContent = record.policy;
  $("parameters").textContent = start.moving_window_s ? t("window", start.moving_window_s) : "";
  const communityOf = new Map();
  record.communities.forEach((members, c) => members.forEach((id) => communityOf.set(id, c)));
  const body = $("participants").querySelector("tbody");
  body.replaceChildren();
  const ids = record.window_totals.map((w) => w.profile_id);
  for (const w of record.window_totals) {
    let pieces = 0;
    let last = null;
    view.turns.slice(0, k).forEach((turn, i) => {
      const n = turn.pieces.filter((p) => p.profile_id === w.profile_id).length;
      pieces += n;
      if (n > 0) last = i;
    });
    const row = body.insertRow();
    row.className = "participant";
    row.dataset.profileId = w.profile_id;
    row.dataset.speakingTime = w.speaking_time.toFixed(1);
    row.dataset.community = communityOf.has(w.profile_id) ? communityOf.get(w.profile_id) : "";
    row.dataset.addressed = String(record.addressed_speaker === w.profile_id);
    row.insertCell().textContent = speakerName(w.profile_id);
    row.insertCell().textContent = w.speaking_time.toFixed(1);
    row.insertCell().textContent = w.number_of_words;
    row.insertCell().textContent = pieces;
    row.insertCell().textContent = last === null ? t("never") : t("turns_ago", k - 1 - last);
    const swatch = row.insertCell();
    swatch.textContent = row.dataset.community === "" ? "" : Number(row.dataset.community) + 1;
    swatch.style.color = COLORS[Number(row.dataset.community) % COLORS.length];
    const profile = view.profiles[w.profile_id];
    row.dataset.enrolled = profile ? String(profile.enrolled) : "";
    row.insertCell().textContent = profile ? t(profile.enrolled ? "yes" : "no") : "—";
  }
  const addressed = record.addressed_speaker ? speakerName(record.addressed_speaker) : "";
  $("decision").textContent = `${t("addressed")}: ${addressed || t("nobody")}` +
    (addressed ? ` — ${reason(record, view.turns[k - 2])}` : "");
  const sentence = (record.robot_sentence || "").replace(/\$([0-9a-fA-F-]{36})/g, (_, id) => speakerName(id));
  $("robot").textContent = sentence ? `${t("robot")}: ${sentence}` : "";
  drawGraph(ids, communityOf, transitions(k, ids), record.addressed_speaker);
  drawCurves(k);
}

function el(name, attributes, parent) {
  const node = document.createElementNS(svgNs, name);
  for (const [key, value] of Object.entries(attributes)) node.setAttribute(key, value);
  if (parent) parent.append(node);
  return node;
}

function drawGraph(ids, communityOf, counts, addressed) {
  const svg = $("graph");
  svg.replaceChildren();
  const n = ids.length;
  const position = ids.map((_, i) => {
    const angle = (2 * Math.PI * i) / Math.max(1, n) - Math.PI / 2;
    return [160 + 115 * Math.cos(angle), 160 + 115 * Math.sin(angle)];
  });
  const out = counts.map((row) => row.reduce((a, b) => a + b, 0));
  for (let a = 0; a < n; a += 1) {
    for (let b = a + 1; b < n; b += 1) {
      const weight = (out[a] ? counts[a][b] / out[a] : 0) + (out[b] ? counts[b][a] / out[b] : 0);
      if (weight <= 0) continue;
      el("line", {
        class: "edge", x1: position[a][0], y1: position[a][1], x2: position[b][0], y2: position[b][1],
        stroke: "#8c959f", "stroke-width": (1 + 5 * weight).toFixed(2), "stroke-opacity": 0.7,
        "data-weight": weight.toFixed(3),
      }, svg);
    }
  }
  ids.forEach((id, i) => {
    const community = communityOf.has(id) ? communityOf.get(id) : 0;
    const node = el("circle", {
      class: "node", cx: position[i][0], cy: position[i][1], r: 20,
      fill: COLORS[community % COLORS.length], stroke: id === addressed ? "#000" : "#fff",
      "stroke-width": id === addressed ? 4 : 2, "data-profile-id": id, "data-community": community,
    }, svg);
    el("title", {}, node).textContent = speakerName(id);
    const label = el("text", { x: position[i][0], y: position[i][1] + 36, "text-anchor": "middle", "font-size": 12 }, svg);
    label.textContent = speakerName(id);
  });
}

function drawCurves(k) {
  const svg = $("curves");
  svg.replaceChildren();
  const turns = view.turns;
  const w = 640;
  const h = 200;
  const pad = 30;
  const maxError = Math.max(1, ...turns.map((r) => r.speaking_time_error));
  const maxCommunities = Math.max(1, ...turns.map((r) => r.number_of_communities));
  const x = (i) => pad + ((w - 2 * pad) * i) / Math.max(1, turns.length - 1);
  const line = (values, max, color, name) => {
    const points = values.map((v, i) => `${x(i).toFixed(1)},${(h - pad - ((h - 2 * pad) * v) / max).toFixed(1)}`);
    el("polyline", { points: points.join(" "), fill: "none", stroke: color, "stroke-width": 2, class: name }, svg);
  };
  el("line", { x1: pad, y1: h - pad, x2: w - pad, y2: h - pad, stroke: "#8c959f" }, svg);
  line(turns.map((r) => r.speaking_time_error), maxError, COLORS[0], "speaking-time-error");
  line(turns.map((r) => r.number_of_communities), maxCommunities, COLORS[1], "communities");
  el("line", { x1: x(k - 1), y1: pad / 2, x2: x(k - 1), y2: h - pad, stroke: "#000", "stroke-dasharray": "3 3" }, svg);
  el("text", { x: pad, y: 14, fill: COLORS[0], "font-size": 12 }, svg).textContent =
    `${t("error_st")} (max ${maxError.toFixed(1)})`;
  el("text", { x: w / 2, y: 14, fill: COLORS[1], "font-size": 12 }, svg).textContent =
    `${t("error_nc")} (max ${maxCommunities})`;
}

$("download-figure").addEventListener("click", (e) => {
  const svg = $("curves").cloneNode(true);
  svg.setAttribute("xmlns", svgNs);
  const blob = new Blob([svg.outerHTML], { type: "image/svg+xml" });
  e.currentTarget.href = URL.createObjectURL(blob);
  e.currentTarget.download = `${view.id || "session"}-curves.svg`;
});
$("lang").addEventListener("change", (e) => {
  params.set("lang", e.target.value);
  location.search = params.toString();
});

applyText();
const sessionId = params.get("session");
(sessionId ? openSession(sessionId) : listSessions()).catch((e) => showError(e.message));
