// Operator view: keeps the fleet state pushed by web_view over /ws and draws it as SVG.
// Frames: {type: "snapshot"|"delta", seq, ...parts}; see uav_fleet_planner/web/view.py.
"use strict";

const NO_UAV = "#7f7f7f";  // an id the scenario does not know; every UAV's colour comes with the map
const SENSOR_FILL = {pending: "#c4c8cd", collected: "#2e9d44", abandoned: "#d33a2c"};
const SVG_NS = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);

let state = null;   // the fleet as last received
let unit = 1;       // metres per (roughly) one screen pixel of the map
let socket = null;
let drawn = {sensors: new Map()};
// the token web_view logs at start-up (its URL with ?token=...); actions need it beyond loopback
const TOKEN = new URLSearchParams(location.search).get("token") || "";

function el(name, attrs, parent) {
  const e = document.createElementNS(SVG_NS, name);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

function colour(uavId) {
  return (state && state.map && state.map.colours[uavId]) || NO_UAV;
}

const pts = (list) => list.map(([x, y]) => `${x},${-y}`).join(" ");

function niceStep(span) {
  const raw = span / 5, p = Math.pow(10, Math.floor(Math.log10(raw)));
  return [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw);
}

function fmtTime(t) {
  if (t === null || t === undefined) return "";
  const s = Math.floor(t), h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60);
  return `T+${h ? h + ":" : ""}${String(m).padStart(2, "0")}:${String(s % 60).padStart(2, "0")}`;
}

function fmtWall(w) {
  return w ? `wall clock ${new Date(w * 1000).toTimeString().slice(0, 8)}` : "";
}

// -- the map ------------------------------------------------------------------------------

function drawMap() {
  const m = state.map, w = m.x_max - m.x_min, h = m.y_max - m.y_min, pad = 0.08 * Math.max(w, h);
  const svg = $("map");
  svg.setAttribute("viewBox", `${m.x_min - pad} ${-m.y_max - pad} ${w + 2 * pad} ${h + 2 * pad}`);
  unit = Math.max(w, h) / 700;
  $("title").textContent = m.name;
  document.title = `${m.name} · operator view`;
  const grid = $("grid");
  grid.replaceChildren();
  el("rect", {x: m.x_min, y: -m.y_max, width: w, height: h, fill: "#fbfaf5", stroke: "#8d918f",
              "stroke-width": 1.2, "vector-effect": "non-scaling-stroke"}, grid);
  const step = niceStep(Math.max(w, h));
  const label = (v) => (step >= 1000 ? `${v / 1000} km` : `${v} m`);
  for (let x = Math.ceil(m.x_min / step) * step; x <= m.x_max; x += step) {
    el("line", {x1: x, y1: -m.y_min, x2: x, y2: -m.y_max, class: "gridline"}, grid);
    el("text", {x: x, y: -m.y_min + 14 * unit, "font-size": 10 * unit, fill: "#8d918f", "text-anchor": "middle"},
       grid).textContent = label(x - m.x_min);
  }
  for (let y = Math.ceil(m.y_min / step) * step; y <= m.y_max; y += step) {
    el("line", {x1: m.x_min, y1: -y, x2: m.x_max, y2: -y, class: "gridline"}, grid);
    el("text", {x: m.x_min - 4 * unit, y: -y + 3 * unit, "font-size": 10 * unit, fill: "#8d918f",
                "text-anchor": "end"}, grid).textContent = label(y - m.y_min);
  }
  for (const g of grid.querySelectorAll(".gridline")) {
    g.setAttribute("stroke", "#e2e0d6");
    g.setAttribute("stroke-width", 1);
    g.setAttribute("vector-effect", "non-scaling-stroke");
  }
  drawOverlay(m, w, h, pad);
  drawAirspace();
  drawSites();
}

function drawAirspace() {
  // the geofence as a dashed green outline, each no-fly zone filled red
  const g = $("airspace");
  g.replaceChildren();
  let zone = 0;
  for (const a of state.map.airspace || []) {
    const fence = a.kind === "geofence";
    const p = el("polygon", {points: a.ring.map(([x, y]) => `${x},${-y}`).join(" "), class: a.kind,
                             fill: fence ? "none" : "rgba(200, 30, 30, 0.18)", stroke: fence ? "#2a8a3a" : "#c81e1e",
                             "stroke-width": fence ? 2 : 1.2, "stroke-dasharray": fence ? "8 4" : "none",
                             "vector-effect": "non-scaling-stroke"}, g);
    el("title", {}, p).textContent = fence ? "geofence: the permitted area" : `no-fly zone ${zone++}`;
  }
}

function drawOverlay(m, w, h, pad) {
  // the scale bar under the map's lower right corner, the north arrow beside its upper right one
  const o = $("overlay");
  o.replaceChildren();
  const len = niceStep(w), x0 = m.x_max - len, y0 = -m.y_min + 0.62 * pad;
  const bar = el("g", {id: "scale-bar"}, o);
  el("rect", {x: x0, y: y0, width: len / 2, height: 4 * unit, fill: "#222"}, bar);
  el("rect", {x: x0 + len / 2, y: y0, width: len / 2, height: 4 * unit, fill: "#fff", stroke: "#222",
              "stroke-width": 1, "vector-effect": "non-scaling-stroke"}, bar);
  for (const [x, text] of [[x0, "0"], [x0 + len / 2, ""], [x0 + len, len >= 1000 ? `${len / 1000} km` : `${len} m`]]) {
    el("text", {x: x, y: y0 + 15 * unit, "font-size": 10 * unit, "text-anchor": "middle", fill: "#333"}, bar)
      .textContent = text;
  }
  const s = 0.22 * pad, nx = m.x_max + 0.5 * pad, ny = -m.y_max + 1.5 * s;
  const north = el("g", {id: "north-arrow"}, o);
  el("path", {d: `M${nx},${ny - s} L${nx + 0.55 * s},${ny + 0.8 * s} L${nx},${ny + 0.4 * s} Z`, fill: "#222"}, north);
  el("path", {d: `M${nx},${ny - s} L${nx - 0.55 * s},${ny + 0.8 * s} L${nx},${ny + 0.4 * s} Z`, fill: "#fff",
              stroke: "#222", "stroke-width": 1, "vector-effect": "non-scaling-stroke"}, north);
  el("text", {x: nx, y: ny + 0.8 * s + 13 * unit, "font-size": 12 * unit, "text-anchor": "middle",
              "font-weight": "bold"}, north).textContent = "N";
}

function drawSites() {
  const g = $("sites"), m = state.map, s = 7 * unit;
  g.replaceChildren();
  const [dx, dy] = m.dock;
  const dock = el("g", {id: "dock"}, g);
  el("rect", {x: dx - s, y: -dy - s, width: 2 * s, height: 2 * s, fill: "#1d2430"}, dock);
  el("text", {x: dx + 1.6 * s, y: -dy + 4 * unit, "font-size": 11 * unit, "font-weight": "bold"}, dock)
    .textContent = "dock";
  for (const [id, [x, y]] of Object.entries(m.starts)) {
    const st = el("g", {class: "start", "data-uav": id}, g);
    el("path", {d: `M${x},${-y - s} L${x + s},${-y + 0.8 * s} L${x - s},${-y + 0.8 * s} Z`, fill: "#fff",
                stroke: colour(id), "stroke-width": 2, "vector-effect": "non-scaling-stroke"}, st);
    el("text", {x: x + 1.4 * s, y: -y + 4 * unit, "font-size": 10 * unit, fill: colour(id)}, st)
      .textContent = `${id} start`;
    el("title", {}, st).textContent = `${id} starts here`;
  }
}

function drawCps() {
  const g = $("cps"), s = 4 * unit;
  g.replaceChildren();
  for (const c of state.cps) {
    const d = el("path", {d: `M${c.x},${-c.y - s} L${c.x + s},${-c.y} L${c.x},${-c.y + s} L${c.x - s},${-c.y} Z`,
                          fill: "none", stroke: "#555", "stroke-width": 1, "vector-effect": "non-scaling-stroke",
                          "data-id": c.id}, g);
    el("title", {}, d).textContent = `collection point ${c.id}: ${c.n} sensor${c.n === 1 ? "" : "s"}`;
  }
}

function drawSensor(s) {
  let c = drawn.sensors.get(s.id);
  if (!c) {
    c = el("circle", {"data-id": s.id, "vector-effect": "non-scaling-stroke"}, $("sensors"));
    el("title", {}, c);
    drawn.sensors.set(s.id, c);
  }
  const assigned = s.s === "assigned";
  c.setAttribute("cx", s.x);
  c.setAttribute("cy", -s.y);
  c.setAttribute("r", unit * (2.5 + 5.5 * (s.p || 0) / 100));
  c.setAttribute("data-state", s.s);
  c.setAttribute("data-uav", s.u || "");
  c.setAttribute("fill", !s.alive ? "#333" : assigned ? "#ffffff" : SENSOR_FILL[s.s] || SENSOR_FILL.pending);
  c.setAttribute("stroke", assigned ? colour(s.u) : s.s === "pending" ? "#7d858f" : "#ffffff");
  c.setAttribute("stroke-width", assigned ? 2.2 : 1);
  let text = `sensor ${s.id} · priority ${s.p}`;
  if (!s.alive) text += " · dead";
  text += s.s === "assigned" ? ` · assigned to ${s.u}` : s.s === "collected" ? ` · collected by ${s.u}` :
          s.s === "abandoned" ? ` · abandoned: ${s.r || "no reason given"}` : " · pending";
  c.firstChild.textContent = text;
}

function drawRoutes() {
  const g = $("routes");
  g.replaceChildren();
  for (const [id, r] of Object.entries(state.routes)) {
    if (r.pts.length) {
      el("polyline", {points: pts(r.pts), fill: "none", stroke: colour(id), "stroke-width": 1.6, "stroke-opacity": 0.75,
                      "stroke-dasharray": "6 4", "vector-effect": "non-scaling-stroke", "data-uav": id,
                      "data-plan": r.plan_id}, g);
    }
  }
}

function drawTracks() {
  const g = $("tracks");
  for (const [id, track] of Object.entries(state.tracks)) {
    let line = g.querySelector(`[data-uav="${id}"]`);
    if (!line) line = el("polyline", {fill: "none", stroke: colour(id), "stroke-width": 2.6, "stroke-linejoin": "round",
                                      "vector-effect": "non-scaling-stroke", "data-uav": id}, g);
    line.setAttribute("points", pts(track));
  }
}

function drawUavs() {
  const g = $("uav-marks"), body = $("uav-table").tBodies[0];
  for (const [id, u] of Object.entries(state.uavs)) {
    if (u.x === null) continue;
    let mark = $(`uav-${id}`);
    if (!mark) {
      mark = el("g", {id: `uav-${id}`, class: "uav", "data-uav": id}, g);
      el("circle", {r: 7 * unit, fill: colour(id), stroke: "#fff", "stroke-width": 2, "vector-effect": "non-scaling-stroke"}, mark);
      el("path", {d: `M${-4 * unit},${-4 * unit} L${4 * unit},${4 * unit} M${4 * unit},${-4 * unit} L${-4 * unit},${4 * unit}`,
                  stroke: "#fff", "stroke-width": 2.2, "vector-effect": "non-scaling-stroke", class: "cross"}, mark);
      el("text", {x: 10 * unit, y: -8 * unit, "font-size": 12 * unit, "font-weight": "bold", fill: colour(id),
                  stroke: "#fff", "stroke-width": 3 * unit, "paint-order": "stroke"}, mark).textContent = id;
      el("title", {}, mark);
    }
    const down = u.state === "FAILED" || u.state === "LOST";
    mark.setAttribute("transform", `translate(${u.x},${-u.y})`);
    mark.setAttribute("data-x", u.x);
    mark.setAttribute("data-y", u.y);
    mark.setAttribute("data-state", u.state);
    mark.querySelector(".cross").setAttribute("visibility", down ? "visible" : "hidden");
    mark.querySelector("circle").setAttribute("fill", down ? "#555" : colour(id));
    mark.querySelector("title").textContent = `${id}: ${u.state}${u.detail ? " (" + u.detail + ")" : ""}`;
    let row = body.querySelector(`tr[data-uav="${id}"]`);
    if (!row) {
      row = body.insertRow();
      row.dataset.uav = id;
      row.innerHTML = `<td><i class="swatch" style="background:${colour(id)}"></i></td><td>${id}</td>` +
                      `<td class="state"></td><td class="battery"><span class="bar"><i></i></span> <span class="pct"></span></td>` +
                      `<td class="read"></td><td class="actions"></td>`;
      for (const a of state.map.actions || []) {
        const b = document.createElement("button");
        b.type = "button";
        b.dataset.action = a.name;
        b.textContent = a.label;
        b.title = state.map.token_required && !TOKEN
          ? "this page needs the token: open the URL with ?token=... that web_view logged at start-up"
          : `calls ${id}/${a.service}`;
        b.hidden = true;
        b.onclick = () => act(a.name, id, b);
        row.querySelector(".actions").appendChild(b);
      }
      [...body.rows].sort((a, b) => a.dataset.uav.localeCompare(b.dataset.uav)).forEach((r) => body.appendChild(r));
    }
    const pct = u.battery === null || u.battery === undefined ? null : u.battery;
    const cell = row.querySelector(".state");
    cell.textContent = u.state;
    cell.className = `state state-${u.state}`;
    cell.title = u.detail || "";
    row.querySelector(".bar").className = `bar${pct !== null && pct < 25 ? " low" : ""}${pct !== null && pct < 8 ? " empty" : ""}`;
    row.querySelector(".bar i").style.width = `${Math.max(0, Math.min(100, pct || 0))}%`;
    row.querySelector(".pct").textContent = pct === null ? "–" : `${pct.toFixed(0)} %`;
    row.querySelector(".read").textContent = u.collected;
    for (const b of row.querySelectorAll(".actions button")) {
      const a = state.map.actions.find((x) => x.name === b.dataset.action);
      b.hidden = !(u.detail || "").startsWith(a.when);
    }
  }
}

// -- actions: the answer comes back here and, for every page, in the events --------------------

async function act(name, uavId, button) {
  button.disabled = true;
  try {
    const r = await fetch("/action", {method: "POST", headers: {"Content-Type": "application/json"},
                                      body: JSON.stringify({action: name, uav: uavId, token: TOKEN})});
    const json = (r.headers.get("Content-Type") || "").includes("json");
    const answer = json ? await r.json() : {ok: false, message: `${r.status} ${await r.text()}`};
    button.dataset.answer = answer.ok ? "ok" : "refused";
    button.title = answer.message;
  } catch (e) {
    button.dataset.answer = "refused";
    button.title = `no answer: ${e}`;
  } finally {
    button.disabled = false;
  }
}

function drawProgress() {
  const p = state.progress;
  $("n-collected").textContent = p.collected;
  $("n-abandoned").textContent = p.abandoned;
  $("n-pending").textContent = p.pending + p.assigned;
  $("n-pending").title = `${p.pending} unassigned, ${p.assigned} assigned`;
  const share = p.total_priority ? ` (${(100 * p.collected_priority / p.total_priority).toFixed(1)} %)` : "";
  $("priority").textContent = `${p.collected_priority.toFixed(0)} of ${p.total_priority.toFixed(0)}${share}`;
  $("priority").title = `the current plan's routes hold ${p.planned_priority.toFixed(0)} more`;
  $("plan-id").textContent = p.plan_id === null ? "waiting for the planner" : `${p.plan_id} (${p.plans} received)`;
  $("replan").textContent = p.replan_wall === null ? "none" :
    `${fmtTime(p.replan_t || 0)}` +
    (p.replan_latency_s === null ? "" : `, ${p.replan_latency_s.toFixed(2)} s after the drop-out`);
  $("replan").title = p.replan_wall === null ? "" : fmtWall(p.replan_wall);
  $("finished").textContent = p.finished ? "finished" : p.dropped.length ? `flying; dropped: ${p.dropped.join(", ")}` : "flying";
}

function addEvents(events) {
  const list = $("events");
  for (const e of events) {
    const li = document.createElement("li");
    li.className = `${e.level} ${e.kind}`;
    li.dataset.kind = e.kind;
    const t = document.createElement("time");
    t.textContent = fmtTime(e.t);   // mission time; the wall clock on hover
    t.title = fmtWall(e.wall);
    li.append(t, document.createTextNode(e.text));
    list.prepend(li);
  }
  while (list.children.length > 200) list.lastChild.remove();
}

function drawCampaign() {
  const box = $("campaign"), dl = $("campaign-fields");
  box.hidden = !state.campaign;
  dl.replaceChildren();
  for (const [k, v] of Object.entries(state.campaign || {})) {
    if (k.startsWith("header.")) continue;
    const dt = document.createElement("dt"), dd = document.createElement("dd");
    dt.textContent = k;
    dd.textContent = String(v);
    dl.append(dt, dd);
  }
}

function drawServer() {
  const s = state.server;
  $("server").textContent = `pages connected: ${s.clients} · frames dropped for slow pages: ${s.dropped_frames} · ` +
                            `update ${state.seq}`;
}

// -- frames -------------------------------------------------------------------------------

function onSnapshot(f) {
  state = f;
  drawn = {sensors: new Map()};
  for (const id of ["sensors", "tracks", "uav-marks"]) $(id).replaceChildren();
  $("uav-table").tBodies[0].replaceChildren();
  $("events").replaceChildren();
  drawMap();
  drawCps();
  state.sensors = new Map(f.sensors.map((s) => [s.id, s]));
  state.sensors.forEach(drawSensor);
  drawRoutes();
  drawTracks();
  drawUavs();
  drawProgress();
  addEvents(f.events);
  drawCampaign();
  drawServer();
}

function onDelta(f) {
  if (f.seq !== state.seq + 1) {   // a frame went missing: ask for the whole state again
    socket.send(JSON.stringify({type: "resync"}));
    return;
  }
  state.seq = f.seq;
  for (const s of f.sensors || []) {
    state.sensors.set(s.id, s);
    drawSensor(s);
  }
  if (f.uavs) {
    Object.assign(state.uavs, f.uavs);
    drawUavs();
  }
  if (f.tracks) {
    if (f.tracks_replace) state.tracks = f.tracks;
    else for (const [id, more] of Object.entries(f.tracks)) (state.tracks[id] = state.tracks[id] || []).push(...more);
    drawTracks();
  }
  if (f.events) {
    state.events.push(...f.events);
    addEvents(f.events);
  }
  if (f.cps) { state.cps = f.cps; drawCps(); }
  if (f.routes) { state.routes = f.routes; drawRoutes(); }
  if (f.progress) { state.progress = f.progress; drawProgress(); }
  if ("campaign" in f) { state.campaign = f.campaign; drawCampaign(); }
  if (f.server) state.server = f.server;
  drawServer();
}

function connect() {
  const link = $("link");
  socket = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
  socket.onopen = () => { link.textContent = "live"; link.className = "link up"; };
  socket.onmessage = (e) => {
    const f = JSON.parse(e.data);
    if (f.type === "snapshot") onSnapshot(f);
    else if (f.type === "delta" && state) onDelta(f);
  };
  socket.onclose = () => {
    link.textContent = "reconnecting…";
    link.className = "link down";
    setTimeout(connect, 1000);
  };
}

connect();
