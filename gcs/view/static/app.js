// aerograsp live view: plain canvas, no libraries. World ENU (x east, y north), metres, vehicle time.
// Protocol: gcs/view/server.py. Testable state: window.aerograspView.stats.
"use strict";

const V = {
  scene: null, keys: [], cols: {}, n: 0, events: [], state: null, mpc: null, link: null, preflight: null,
  frame: null, done: false, dirtyMap: true, dirtyPlots: true,
  stats: { connected: false, ticks: 0, samples: 0, pathPoints: 0, forcePoints: 0, contactForcePoints: 0,
           frames: 0, obstaclesDrawn: 0, solidsDrawn: 0, predictedPoints: 0, vehicle: null, phase: null,
           done: false, mapDraws: 0, lastControl: null, autopilotTexts: 0, modeChanges: 0, deniedCommands: 0 },
};
window.aerograspView = V;
const $ = (id) => document.getElementById(id);
const PHASE_COLOURS = { preflight: "#6e7681", takeoff: "#58a6ff", approach: "#1f6feb", descend: "#a371f7",
  contact: "#f0883e", close: "#db6d28", lift: "#d29922", transit: "#2ea043", release: "#56d364",
  return: "#388bfd", land: "#8b949e", done: "#3fb950", abort_land: "#f85149", aborted: "#da3633", end: "#3fb950" };

// ------------------------------------------------------------------------------------ data
function resetData() {
  V.cols = {}; for (const k of V.keys) V.cols[k] = [];
  V.n = 0; V.events = []; V.mpc = null; V.done = false;
  $("events").innerHTML = ""; V.stats.autopilotTexts = V.stats.modeChanges = V.stats.deniedCommands = 0;
}
function addSamples(rows) {
  const keys = V.keys;
  for (const r of rows) {               // r = [seq, ...values in keys order]
    for (let i = 0; i < keys.length; i++) V.cols[keys[i]].push(r[i + 1]);
    V.n++;
    if (r[keys.indexOf("f_m_n") + 1] !== null) V.stats.forcePoints++;
    if (r[keys.indexOf("zeta") + 1] === 1 && r[keys.indexOf("f_m_n") + 1] !== null) V.stats.contactForcePoints++;
  }
  V.stats.samples = V.n;
}
function onMessage(msg) {
  if (msg.type === "scene") {
    V.scene = msg; V.keys = msg.sample_keys; resetData();
    $("mission").textContent = msg.mission; $("mode").textContent = msg.live ? "live" : "replay";
    V.stats.forcePoints = 0; V.stats.contactForcePoints = 0;
    updateControls(); V.dirtyMap = true;
  } else if (msg.type === "tick") {
    V.stats.ticks++;
    if (msg.samples.length) { addSamples(msg.samples); V.dirtyPlots = true; }
    if (msg.events.length) renderEvents(msg.events);
    if (msg.state) V.state = msg.state;
    if (msg.mpc) V.mpc = msg.mpc;
    if (msg.link) { V.link = msg.link; renderTable("link", msg.link); }
    if (msg.preflight) { V.preflight = msg.preflight; renderTable("preflight", msg.preflight); }
    if (msg.done && !V.done) { V.done = true; V.stats.done = true; updateControls(); }
    renderState(); V.dirtyMap = true;
  } else if (msg.type === "frame") {
    drawFrame(msg);
  }
}

// ------------------------------------------------------------------------------ websocket
function connect() {
  const ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws");
  ws.onopen = () => { V.stats.connected = true; $("conn").textContent = "connected"; $("conn").className = "ok"; };
  ws.onmessage = (e) => onMessage(JSON.parse(e.data));
  ws.onclose = () => {
    V.stats.connected = false; $("conn").textContent = V.done ? "finished" : "offline";
    $("conn").className = V.done ? "ok" : "bad";
    if (!V.done) setTimeout(connect, 1000);
  };
}

// --------------------------------------------------------------------------------- control
function token() { return $("token").value.trim(); }
function updateControls() {
  const can = V.scene && V.scene.control && !V.done;
  const has = token().length > 0;
  $("btn-hold").disabled = $("btn-land").disabled = !(can && has);
  $("control").style.display = V.scene && !V.scene.control ? "none" : "";
  if (!can) $("control-msg").textContent = V.done ? "flight over" : "read-only";
  else if (!has) $("control-msg").textContent = "read-only: enter the token printed on the console";
  else if (!V.stats.lastControl) $("control-msg").textContent = "control enabled";
}
async function control(action, tok) {
  const res = await fetch("/control", { method: "POST", headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ action, token: tok === undefined ? token() : tok }) });
  let body = {}; try { body = await res.json(); } catch (e) { /* not JSON */ }
  V.stats.lastControl = { action, status: res.status, message: body.message || "" };
  $("control-msg").textContent = `${action}: ${res.status === 200 ? "sent" : "refused (" + res.status + ")"} ${body.message || ""}`;
  $("control-msg").className = res.status === 200 ? "ok" : "bad";
  return V.stats.lastControl;
}
V.control = control;

// ------------------------------------------------------------------------------------ map
function fitCanvas(c) {
  const r = window.devicePixelRatio || 1, w = c.clientWidth, h = c.clientHeight;
  if (c.width !== Math.round(w * r) || c.height !== Math.round(h * r)) { c.width = Math.round(w * r); c.height = Math.round(h * r); }
  const g = c.getContext("2d"); g.setTransform(r, 0, 0, r, 0, 0); return [g, w, h];
}
function mapTransform(w, h) {
  const [x0, y0, x1, y1] = V.scene.bounds;
  const s = Math.min(w / (x1 - x0), h / (y1 - y0));
  const ox = (w - s * (x1 - x0)) / 2, oy = (h - s * (y1 - y0)) / 2;
  return { s, px: (x) => ox + (x - x0) * s, py: (y) => h - oy - (y - y0) * s };
}
function drawMap() {
  const [g, w, h] = fitCanvas($("map"));
  g.fillStyle = "#0f1318"; g.fillRect(0, 0, w, h);
  if (!V.scene) return;
  const T = mapTransform(w, h), sc = V.scene, st = V.state;
  // grid, 1 m (every 5 m stronger)
  const [x0, y0, x1, y1] = sc.bounds;
  for (let x = Math.ceil(x0); x <= x1; x++) { g.strokeStyle = x % 5 ? "#1a2029" : "#26303c"; line(g, T.px(x), T.py(y0), T.px(x), T.py(y1)); }
  for (let y = Math.ceil(y0); y <= y1; y++) { g.strokeStyle = y % 5 ? "#1a2029" : "#26303c"; line(g, T.px(x0), T.py(y), T.px(x1), T.py(y)); }
  // simulator solids
  let nSolids = 0;
  for (const o of sc.solids) {
    g.fillStyle = o.color + "99"; g.strokeStyle = "#9aa4b2"; g.lineWidth = 1;
    g.save(); g.translate(T.px(o.x), T.py(o.y));
    if (o.shape === "box") { g.rotate(-(o.yaw || 0)); g.fillRect(-o.sx * T.s / 2, -o.sy * T.s / 2, o.sx * T.s, o.sy * T.s); g.strokeRect(-o.sx * T.s / 2, -o.sy * T.s / 2, o.sx * T.s, o.sy * T.s); }
    else { g.beginPath(); g.arc(0, 0, o.r * T.s, 0, 2 * Math.PI); g.fill(); g.stroke(); }
    g.restore(); nSolids++;
  }
  // MPC obstacle ellipses, and inflated by the body radius (dashed)
  let nObst = 0;
  for (const o of sc.obstacles) {
    g.beginPath(); g.ellipse(T.px(o.x), T.py(o.y), o.a * T.s, o.b * T.s, 0, 0, 2 * Math.PI);
    g.fillStyle = "rgba(240,136,62,0.16)"; g.fill(); g.strokeStyle = "#f0883e"; g.lineWidth = 1.5; g.stroke();
    g.setLineDash([3, 3]); g.beginPath();
    g.ellipse(T.px(o.x), T.py(o.y), (o.a + sc.body_radius_m) * T.s, (o.b + sc.body_radius_m) * T.s, 0, 0, 2 * Math.PI);
    g.strokeStyle = "rgba(240,136,62,0.45)"; g.lineWidth = 1; g.stroke(); g.setLineDash([]);
    nObst++;
  }
  V.stats.obstaclesDrawn = nObst; V.stats.solidsDrawn = nSolids;
  // route via points
  g.fillStyle = "#8b949e";
  for (const leg of ["approach", "transit", "return"]) for (const p of sc.route[leg]) { g.beginPath(); g.arc(T.px(p[0]), T.py(p[1]), 2.5, 0, 2 * Math.PI); g.fill(); }
  // drop-off
  circle(g, T.px(sc.dropoff.x), T.py(sc.dropoff.y), sc.dropoff.r * T.s, "#3fb950", "rgba(63,185,80,0.15)", 2);
  label(g, "D", T.px(sc.dropoff.x) + sc.dropoff.r * T.s + 3, T.py(sc.dropoff.y), "#3fb950");
  // home
  g.strokeStyle = "#c9d1d9"; g.lineWidth = 1.5; g.strokeRect(T.px(sc.home[0]) - 6, T.py(sc.home[1]) - 6, 12, 12);
  label(g, "S", T.px(sc.home[0]) + 9, T.py(sc.home[1]), "#c9d1d9");
  // payload prior and its uncertainty
  const pp = sc.payload;
  g.setLineDash([5, 4]); circle(g, T.px(pp.x), T.py(pp.y), pp.uncertainty_m * T.s, "#e3b341", "rgba(227,179,65,0.08)", 1.5); g.setLineDash([]);
  cross(g, T.px(pp.x), T.py(pp.y), 5, "#e3b341");
  // path so far
  const X = V.cols.x_m || [], Y = V.cols.y_m || [];
  g.strokeStyle = "#58a6ff"; g.lineWidth = 2; g.beginPath();
  let started = false, nPath = 0;
  for (let i = 0; i < X.length; i++) {
    if (X[i] === null || Y[i] === null) continue;
    if (!started) { g.moveTo(T.px(X[i]), T.py(Y[i])); started = true; } else g.lineTo(T.px(X[i]), T.py(Y[i]));
    nPath++;
  }
  g.stroke(); V.stats.pathPoints = nPath;
  // MPC predicted horizon
  V.stats.predictedPoints = 0;
  if (V.mpc && st && st.zeta === 0 && !V.done) {
    g.strokeStyle = "#d2a8ff"; g.lineWidth = 2; g.beginPath();
    V.mpc.X.forEach((p, i) => (i ? g.lineTo(T.px(p[0]), T.py(p[1])) : g.moveTo(T.px(p[0]), T.py(p[1]))));
    g.stroke(); V.stats.predictedPoints = V.mpc.X.length;
  }
  if (st) {
    // camera estimate (the MPC's p_vis) and the grasp funnel around it
    const confirmed = st.c_lock === 1 || ["descend", "contact", "close"].includes(st.phase);
    if (st.vis_x_m !== null && st.vis_y_m !== null && ["approach", "descend", "contact", "close"].includes(st.phase)) {
      if (sc.funnel_radius_m) { g.setLineDash([2, 3]); circle(g, T.px(st.vis_x_m), T.py(st.vis_y_m), sc.funnel_radius_m * T.s, "#7ee787", null, 1.5); g.setLineDash([]); }
      circle(g, T.px(st.vis_x_m), T.py(st.vis_y_m), 4, confirmed ? "#7ee787" : "#e3b341", confirmed ? "#7ee787" : null, 1.5);
    }
    if (st.det_x_m !== null && st.det_y_m !== null) cross(g, T.px(st.det_x_m), T.py(st.det_y_m), 4, "#7ee787");
    // payload truth (simulator), display only
    if (st.payload_x_m !== null && st.payload_y_m !== null) circle(g, T.px(st.payload_x_m), T.py(st.payload_y_m), Math.max(pp.diameter_m / 2 * T.s, 2.5), "#ffffff", "#2ea043", 1);
    // carrot
    if (st.ref_x_m !== null && st.ref_y_m !== null && st.zeta === 0 && !V.done) circle(g, T.px(st.ref_x_m), T.py(st.ref_y_m), 4, "#ff7b72", "#ff7b72", 1);
    // vehicle: triangle along the yaw
    if (st.x_m !== null && st.y_m !== null) {
      const cx = T.px(st.x_m), cy = T.py(st.y_m), a = -(st.yaw_rad || 0), r = 9;
      g.save(); g.translate(cx, cy); g.rotate(a);
      g.beginPath(); g.moveTo(r, 0); g.lineTo(-r * 0.7, r * 0.6); g.lineTo(-r * 0.4, 0); g.lineTo(-r * 0.7, -r * 0.6); g.closePath();
      g.fillStyle = "#ffffff"; g.fill(); g.strokeStyle = "#1f6feb"; g.lineWidth = 1.5; g.stroke(); g.restore();
      circle(g, cx, cy, sc.body_radius_m * T.s, "rgba(255,255,255,0.5)", null, 1);
      V.stats.vehicle = [st.x_m, st.y_m];
    }
  }
  // scale bar
  g.strokeStyle = "#c9d1d9"; g.lineWidth = 2; line(g, 12, h - 12, 12 + 2 * T.s, h - 12); label(g, "2 m", 16 + 2 * T.s, h - 12, "#c9d1d9");
  V.stats.mapDraws++;
}
function line(g, x0, y0, x1, y1) { g.beginPath(); g.moveTo(x0, y0); g.lineTo(x1, y1); g.stroke(); }
function circle(g, x, y, r, stroke, fill, lw) {
  g.beginPath(); g.arc(x, y, Math.max(r, 0.5), 0, 2 * Math.PI);
  if (fill) { g.fillStyle = fill; g.fill(); }
  if (stroke) { g.strokeStyle = stroke; g.lineWidth = lw || 1; g.stroke(); }
}
function cross(g, x, y, r, c) { g.strokeStyle = c; g.lineWidth = 2; line(g, x - r, y - r, x + r, y + r); line(g, x - r, y + r, x + r, y - r); }
function label(g, t, x, y, c) { g.fillStyle = c; g.font = "11px system-ui"; g.textBaseline = "middle"; g.fillText(t, x, y); }

// ---------------------------------------------------------------------------------- plots
const PLOTS = [
  { id: "p-force", series: [["f_m_n", "#f0883e"], ["f_ref_n", "#8b949e", [4, 3]]], nominal: true },
  { id: "p-beta", series: [["beta", "#d2a8ff"]], range: [0, 1.05] },
  { id: "p-zeta", series: [["zeta", "#58a6ff"]], range: [-0.1, 1.1], step: true },
  { id: "p-alt", series: [["z_m", "#7ee787"]] },
  { id: "p-vel", series: [["vx_m_s", "#ff7b72"], ["cmd_vx_m_s", "#ff7b72", [4, 3]], ["vy_m_s", "#7ee787"],
                          ["cmd_vy_m_s", "#7ee787", [4, 3]], ["vz_m_s", "#58a6ff"], ["cmd_vz_m_s", "#58a6ff", [4, 3]]] },
  { id: "p-mpc", series: [["mpc_solve_ms", "#e3b341"]], dots: true },
];
function drawPlot(p) {
  const [g, w, h] = fitCanvas($(p.id));
  g.fillStyle = "#11151b"; g.fillRect(0, 0, w, h);
  const t = V.cols.t_s || [];
  if (!t.length) return;
  const L = 34, R = 6, Tp = 6, B = 16;
  const t0 = t[0], t1 = Math.max(t[t.length - 1], t0 + 1);
  let lo = Infinity, hi = -Infinity;
  const nominal = p.nominal && V.scene ? V.scene.nominal_force_n : null;
  if (p.range) [lo, hi] = p.range;
  else {
    for (const [k] of p.series) for (const v of V.cols[k] || []) if (v !== null) { if (v < lo) lo = v; if (v > hi) hi = v; }
    if (nominal !== null) { lo = Math.min(lo, nominal); hi = Math.max(hi, nominal); }
    if (!isFinite(lo)) { lo = 0; hi = 1; }
    if (hi - lo < 1e-6) { hi += 0.5; lo -= 0.5; }
    const m = 0.06 * (hi - lo); lo -= m; hi += m;
  }
  const X = (v) => L + (v - t0) / (t1 - t0) * (w - L - R), Y = (v) => Tp + (hi - v) / (hi - lo) * (h - Tp - B);
  g.strokeStyle = "#2c323d"; g.lineWidth = 1; g.strokeRect(L, Tp, w - L - R, h - Tp - B);
  g.fillStyle = "#8a93a3"; g.font = "10px system-ui"; g.textBaseline = "middle";
  g.fillText(fmt(hi), 2, Y(hi)); g.fillText(fmt(lo), 2, Y(lo));
  if (lo < 0 && hi > 0) { g.strokeStyle = "#2c323d"; line(g, L, Y(0), w - R, Y(0)); }
  g.textBaseline = "top"; g.fillText(`${t0.toFixed(0)} s`, L, h - B + 3); g.fillText(`${t1.toFixed(0)} s`, w - R - 30, h - B + 3);
  // phase changes as thin vertical lines
  for (const e of V.events) if (e.t_s !== null && e.t_s >= t0) { g.strokeStyle = (PHASE_COLOURS[e.phase] || "#444") + "66"; line(g, X(e.t_s), Tp, X(e.t_s), h - B); }
  g.save(); g.beginPath(); g.rect(L, Tp, w - L - R, h - Tp - B); g.clip();
  for (const [k, colour, dash] of p.series) {
    const v = V.cols[k] || [];
    g.strokeStyle = colour; g.fillStyle = colour; g.lineWidth = 1.4; g.setLineDash(dash || []);
    if (p.dots) { for (let i = 0; i < v.length; i++) if (v[i] !== null) g.fillRect(X(t[i]) - 1, Y(v[i]) - 1, 2, 2); continue; }
    g.beginPath(); let pen = false, last = null;
    for (let i = 0; i < v.length; i++) {
      if (v[i] === null) { pen = false; continue; }
      const x = X(t[i]), y = Y(v[i]);
      if (!pen) { g.moveTo(x, y); pen = true; } else { if (p.step && last !== null) g.lineTo(x, Y(last)); g.lineTo(x, y); }
      last = v[i];
    }
    g.stroke();
  }
  g.setLineDash([]); g.restore();
}
function fmt(v) { if (Number.isInteger(v)) return String(v); return Math.abs(v) >= 100 ? v.toFixed(0) : Math.abs(v) >= 10 ? v.toFixed(1) : v.toFixed(2); }

// ------------------------------------------------------------------------- camera, panels
const camImg = new Image();
function drawFrame(msg) {
  camImg.onload = () => {
    const c = $("camera"), g = c.getContext("2d");
    if (c.width !== msg.width || c.height !== msg.height) { c.width = msg.width; c.height = msg.height; }
    g.drawImage(camImg, 0, 0);
    for (const d of msg.detections) {
      if (d.u_px === null || d.v_px === null) continue;
      const r = Math.max(Math.sqrt((d.area_px || 0) / Math.PI) * 1.4, 6);
      g.strokeStyle = d.accepted ? "#3fb950" : "#e3b341"; g.lineWidth = 2;
      g.beginPath(); g.arc(d.u_px, d.v_px, r, 0, 2 * Math.PI); g.stroke();
      g.fillStyle = g.strokeStyle; g.font = "11px system-ui";
      g.fillText(d.accepted ? `payload ${d.depth_m !== null ? d.depth_m.toFixed(2) + " m" : ""}` : d.reason, d.u_px + r + 3, d.v_px);
    }
    V.stats.frames++; $("cam-none").textContent = "";
    const det = msg.detections.find((d) => d.accepted);
    $("cam-info").textContent = `t = ${msg.t_s.toFixed(2)} s #${msg.seq}${det ? "  detected" : ""}`;
  };
  camImg.src = "data:image/jpeg;base64," + msg.jpeg;
}
function drawTimeline() {
  const [g, w, h] = fitCanvas($("timeline"));
  g.fillStyle = "#11151b"; g.fillRect(0, 0, w, h);
  const ev = V.events.filter((e) => e.t_s !== null && e.phase !== "end");
  if (!ev.length || !V.state) return;
  const t0 = ev[0].t_s, t1 = Math.max(V.state.t_s, t0 + 1);
  for (let i = 0; i < ev.length; i++) {
    const a = ev[i].t_s, b = i + 1 < ev.length ? ev[i + 1].t_s : t1;
    const x0 = (a - t0) / (t1 - t0) * w, x1 = (b - t0) / (t1 - t0) * w;
    g.fillStyle = PHASE_COLOURS[ev[i].phase] || "#444"; g.fillRect(x0, 4, Math.max(x1 - x0, 1), h - 8);
    if (x1 - x0 > 34) { g.fillStyle = "#fff"; g.font = "10px system-ui"; g.textBaseline = "middle"; g.fillText(ev[i].phase, x0 + 3, h / 2); }
  }
}
// Events: phase changes (no kind: the timeline and the plots' lines) and the event log's records
// (statustext, mode, command, foreign). Autopilot text goes in as textContent, never as HTML.
const SEVERE = /^(EMERGENCY|ALERT|CRITICAL|ERROR)$/;
const short = (name, prefix) => (name || "?").replace(prefix, "");
function eventLine(e) {
  switch (e.kind) {
    case undefined:
      if (e.phase === "end") return [`end: ${e.success ? "mission succeeded" : "mission failed"}${e.abort_kind ? " (" + e.abort_kind + ")" : ""}${e.reason ? ": " + e.reason : ""}`, e.reason ? "abort" : ""];
      return [`${e.from ? e.from + " \u2192 " : ""}${e.phase}${e.reason ? ": " + e.reason : ""}`,
              e.reason || e.phase === "abort_land" || e.phase === "aborted" ? "abort" : ""];
    case "statustext":
      V.stats.autopilotTexts++;
      return [`autopilot [${e.severity}] ${e.text}${e.complete === false ? " [incomplete]" : ""}`,
              "statustext " + (SEVERE.test(e.severity) ? "abort" : e.severity === "WARNING" ? "warn" : "")];
    case "mode":
      V.stats.modeChanges++;
      return [`mode ${e.previous ? e.previous + " \u2192 " : ""}${e.mode}${e.by ? " by " + e.by.replace(/_/g, " ") : ""}`,
              "mode " + (e.by && e.by !== "gcs" ? "warn" : "dim")];
    case "command":
      if (e.result === "MAV_RESULT_ACCEPTED") return null;  // accepted ones are in events.jsonl
      V.stats.deniedCommands++;
      return [`${short(e.command, "MAV_CMD_")} ${short(e.result, "MAV_RESULT_").toLowerCase().replace(/_/g, " ")}${e.reason ? ": " + e.reason : ""}`, "command abort"];
    case "foreign": return [`other station: ${e.what}`, "warn"];
    default: return [String(e.kind), "dim"];
  }
}
function renderEvents(events) {
  const ol = $("events");
  for (const e of events) {
    if (e.kind === undefined) V.events.push(e);
    const line = eventLine(e);
    if (line === null) continue;
    const li = document.createElement("li");
    li.textContent = (e.t_s === null || e.t_s === undefined ? "" : `${e.t_s.toFixed(2)} s `) + line[0];
    li.className = line[1].trim();
    if (e.kind === "mode" && e.reason) li.title = e.reason;
    ol.appendChild(li);
  }
  ol.scrollTop = ol.scrollHeight;
}
function renderTable(id, obj) {
  const tb = $(id); tb.innerHTML = "";
  for (const [k, v] of Object.entries(obj)) {
    const tr = document.createElement("tr"), a = document.createElement("td"), b = document.createElement("td");
    a.textContent = k.replace(/_/g, " ");
    b.textContent = v === true ? "ok" : v === false ? "FAIL" : v === null ? "\u2013" : typeof v === "number" ? fmt(v) : String(v);
    if (v === false || (typeof v === "string" && /fail|lost/i.test(v))) b.className = "bad"; else if (v === true) b.className = "ok";
    tr.append(a, b); tb.appendChild(tr);
  }
}
function renderState() {
  const s = V.state; if (!s) return;
  const ph = $("phase"); ph.textContent = V.done ? (s.phase === "done" ? "done" : s.phase) : s.phase;
  ph.className = "chip" + (/abort/.test(s.phase) ? " abort" : s.phase === "done" ? " done" : "");
  ph.style.background = PHASE_COLOURS[s.phase] || ""; V.stats.phase = s.phase;
  $("clock").textContent = `t = ${s.t_s.toFixed(2)} s`;
  renderTable("state", { position: s.x_m === null ? null : `${fmt(s.x_m)}, ${fmt(s.y_m)}, ${fmt(s.z_m)} m`,
    "yaw deg": s.yaw_rad === null ? null : s.yaw_rad * 180 / Math.PI, zeta: s.zeta, c_lock: s.c_lock,
    force_n: s.f_m_n, beta: s.beta, gripper: s.gripper_state, payload: s.payload_attached === null ? null : s.payload_attached ? "attached" : "not attached",
    mass_est_kg: s.mass_est_kg, mpc: s.mpc_status });
}

// ------------------------------------------------------------------------------------ loop
let lastPlots = 0;
function frame(ts) {
  if (V.dirtyMap) { V.dirtyMap = false; drawMap(); drawTimeline(); }
  if (V.dirtyPlots && ts - lastPlots > 200) { V.dirtyPlots = false; lastPlots = ts; PLOTS.forEach(drawPlot); }
  requestAnimationFrame(frame);
}
window.addEventListener("resize", () => { V.dirtyMap = V.dirtyPlots = true; });
$("token").addEventListener("input", updateControls);
$("btn-hold").addEventListener("click", () => control("hold"));
$("btn-land").addEventListener("click", () => control("land"));
const m = /token=([^&]+)/.exec(location.hash); if (m) $("token").value = decodeURIComponent(m[1]);
updateControls(); connect(); requestAnimationFrame(frame);
