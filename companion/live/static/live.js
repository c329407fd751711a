// Isoline's live map: the flight record's events (server-sent), drawn on a Leaflet map.
// Local metres (x east, y north from the mission's origin) are put on the map by a
// local tangent plane: exact to millimetres over a survey's few kilometres.
"use strict";
const R = 6378137.0;  // WGS84 equatorial radius [m]
const COLOURS = ["#2c7bb6", "#abd9e9", "#ffffbf", "#fdae61", "#d7191c"];
const map = L.map("map", { zoomSnap: 0.25, attributionControl: false });
map.setView([0, 0], 3);
const state = {};
const layers = { grid: L.layerGroup().addTo(map), readings: L.layerGroup().addTo(map),
  boundary: L.layerGroup().addTo(map) };
const track = L.polyline([], { color: "#444", weight: 2 }).addTo(map);
const vehicle = L.marker([0, 0], { icon: L.divIcon({ className: "vehicle", html: '<div id="arrow">&#9650;</div>',
  iconSize: [22, 22], iconAnchor: [11, 11] }) });
const $ = (id) => document.getElementById(id);
window.isoline = state;  // for whoever watches the page (its tests)

function reset() {
  Object.assign(state, { origin: null, units: "counts", beta: null, readings: [],
    track: [], times: [], fitted: false, following: true, outcome: null, area_m2: null, heading_deg: null });
  layers.readings.clearLayers(); layers.boundary.clearLayers(); track.setLatLngs([]);
  vehicle.remove();
  for (const id of ["boundary", "outcome", "event"]) $(id).textContent = "";
  $("readings").textContent = "0"; $("phase").textContent = "-";
}

function toLatLng(xy) {
  const [lat0, lon0] = state.origin;
  const lat = lat0 + (xy[1] / R) * 180 / Math.PI;
  const lon = lon0 + (xy[0] / (R * Math.cos(lat0 * Math.PI / 180))) * 180 / Math.PI;
  return [lat, lon];
}

function colour(value) {
  // the readings' range on a log scale, the threshold (beta) at its middle when known
  const vs = state.readings.map((r) => Math.log(Math.max(r.value, 1)));
  const lo = Math.min(...vs), hi = Math.max(...vs);
  let f = hi > lo ? (Math.log(Math.max(value, 1)) - lo) / (hi - lo) : 0.5;
  f = Math.min(Math.max(f, 0), 1);
  return COLOURS[Math.min(COLOURS.length - 1, Math.floor(f * COLOURS.length))];
}

function legend() {
  if (!state.readings.length) return;
  const values = state.readings.map((r) => r.value);
  const beta = state.beta === null ? "" : ` (threshold ${state.beta.toPrecision(3)})`;
  $("legend").innerHTML = `<div>reading, ${state.units}${beta}</div><div class="bar"></div>` +
    `<div class="ends"><span>${Math.min(...values).toPrecision(3)}</span>` +
    `<span>${Math.max(...values).toPrecision(3)}</span></div>`;
}

function redrawReadings() {
  layers.readings.clearLayers();
  for (const r of state.readings) {
    L.circleMarker(toLatLng(r.xy_m), { radius: 4, weight: 0, fillOpacity: 0.9,
      fillColor: colour(r.value) }).addTo(layers.readings);
  }
  legend();
}

function fitOnce(xy, span_m) {
  if (state.fitted) return;
  state.fitted = true;
  const a = toLatLng([xy[0] - span_m, xy[1] - span_m]), b = toLatLng([xy[0] + span_m, xy[1] + span_m]);
  map.fitBounds([a, b]);
}

function follow() {
  // keep the readings and the vehicle in view, until the crew moves the map themselves
  if (!state.following || !state.readings.length) return;
  const bounds = L.latLngBounds(state.readings.map((r) => toLatLng(r.xy_m)));
  if (state.track.length) bounds.extend(toLatLng(state.track[state.track.length - 1]));
  map.fitBounds(bounds.pad(0.2), { animate: false });
}
map.on("dragstart", () => { state.following = false; });

function drawGrid() {
  // a metric grid in the mission's frame: no tiles on a drone without internet
  layers.grid.clearLayers();
  if (!state.origin) return;
  const b = map.getBounds(), o = state.origin;
  const k = (R * Math.PI) / 180;
  const x0 = (b.getWest() - o[1]) * k * Math.cos(o[0] * Math.PI / 180);
  const x1 = (b.getEast() - o[1]) * k * Math.cos(o[0] * Math.PI / 180);
  const y0 = (b.getSouth() - o[0]) * k, y1 = (b.getNorth() - o[0]) * k;
  const raw = (x1 - x0) / 8, p = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw);
  const line = { color: "#ccc", weight: 1, interactive: false };
  for (let x = Math.ceil(x0 / step) * step; x <= x1; x += step) {
    L.polyline([toLatLng([x, y0]), toLatLng([x, y1])], line).addTo(layers.grid);
  }
  for (let y = Math.ceil(y0 / step) * step; y <= y1; y += step) {
    L.polyline([toLatLng([x0, y]), toLatLng([x1, y])], line).addTo(layers.grid);
  }
  L.marker(toLatLng([x0, y0]), { icon: L.divIcon({ className: "grid-label",
    html: `grid ${step} m`, iconAnchor: [-4, 16] }) }).addTo(layers.grid);
}
map.on("moveend", drawGrid);

const handlers = {
  mission(r) {
    const m = r.mission;
    state.origin = [m.origin.lat_deg, m.origin.lon_deg];
    state.units = m.sensor.units;
    $("mission").textContent = m.name || "Isoline";
    fitOnce(m.mission.start_m, 8);
    drawGrid();
  },
  phase(r) { $("phase").textContent = r.phase; },
  status(r) { if (r.beta !== null && r.beta !== undefined) state.beta = r.beta; },
  event(r) { $("event").textContent = r.text; },
  measurement(r) {
    state.readings.push(r); state.times.push(r.t);
    $("readings").textContent = String(state.readings.length);
    if (state.readings.length % 10 === 1) { redrawReadings(); follow(); }
    else L.circleMarker(toLatLng(r.xy_m), { radius: 4, weight: 0, fillOpacity: 0.9,
      fillColor: colour(r.value) }).addTo(layers.readings);
  },
  track(r) {
    for (const xy of r.xy_m) state.track.push(xy);
    const n = state.track.length;
    if (!n) return;
    track.setLatLngs(state.track.map(toLatLng));
    const [x, y] = state.track[n - 1];
    if (n > 1) {
      const [px, py] = state.track[n - 2];
      state.heading_deg = (Math.atan2(x - px, y - py) * 180) / Math.PI;  // from north
    }
    vehicle.setLatLng(toLatLng([x, y])).addTo(map);
    const arrow = $("arrow");  // its heading, from north, as the track last went
    if (arrow) arrow.style.transform = `rotate(${state.heading_deg || 0}deg)`;
  },
  boundary(r) {
    layers.boundary.clearLayers();
    if (r.outer_m) {
      const rings = [r.outer_m.map(toLatLng)].concat(r.inner_m ? [r.inner_m.map(toLatLng)] : []);
      L.polygon(rings, { color: "#7b3294", weight: 1, fillOpacity: 0.15, dashArray: "4 4" })
        .addTo(layers.boundary);
    }
    L.polygon(r.ring_m.map(toLatLng), { color: "#7b3294", weight: 3, fill: false })
      .addTo(layers.boundary);
    state.area_m2 = r.boundary_area_m2;
    follow();
    $("boundary").textContent = `boundary: area ${r.boundary_area_m2.toFixed(1)} m\u00b2, ` +
      `perimeter ${r.boundary_perimeter_m.toFixed(1)} m`;
  },
  end(r) {
    state.outcome = r.outcome || null;
    $("outcome").textContent = `outcome: ${state.outcome}`;
    redrawReadings();
    follow();
  },
};

function connect() {
  const source = new EventSource("/events");
  source.addEventListener("reset", () => { reset(); $("link").textContent = "live";
    $("link").className = "ok"; });
  source.onmessage = (e) => {
    const r = JSON.parse(e.data);
    const handle = handlers[r.kind];
    if (handle && (state.origin || r.kind === "mission")) handle(r);
  };
  source.onerror = () => {
    $("link").textContent = "connection to the companion lost: reconnecting ...";
    $("link").className = "lost";
  };
}
reset();
connect();
