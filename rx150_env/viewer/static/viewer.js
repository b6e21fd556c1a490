/* rx150 viewer: one run of the arm, its timeline, plots and mission, from the page's JSON.
 *
 * The arm is drawn from the MuJoCo model's own geoms; each frame's body poses come from
 * `kinematics` below, the steps of MuJoCo's mj_kinematics on the frame's qpos. The page's state
 * (time, frame, each track's qpos and body positions, each plot's values at the cursor) is
 * window.rx150.state(), also written to <pre id="rx150-state"> for a test to read.
 * Query string: ?t=SECONDS (start time), ?beside=1 (tracks side by side), ?play=1.
 */
(function () {
  "use strict";
  const DATA = JSON.parse(document.getElementById("rx150-data").textContent);
  const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
    "#7f7f7f", "#bcbd22", "#17becf"];
  const BESIDE_OFFSET = 0.45; // m along -y between tracks drawn side by side

  function esc(text) { // names come from files (a mission's, a dataset's): never markup
    return String(text).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
  }
  function f32(b64) {
    if (b64 === null || b64 === undefined) return null;
    const bin = atob(b64), bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    return new Float32Array(bytes.buffer);
  }

  // ---------- data ----------
  const scene = DATA.scene, nq = scene.nq;
  const times = f32(DATA.time), nframes = times.length;
  const t0 = times[0], t1 = times[nframes - 1];
  const tracks = DATA.tracks.map((tr) => ({ name: tr.name, rgba: tr.rgba, qpos: f32(tr.qpos),
    ee: f32(tr.ee) }));
  const plots = DATA.plots.map((p) => ({ title: p.title, unit: p.unit,
    series: p.series.map((s, i) => ({ name: s.name, t: f32(s.t), v: f32(s.v), dashed: s.dashed,
      color: COLORS[(s.color === null || s.color === undefined ? i : s.color) % COLORS.length] })) }));
  const mission = DATA.mission && { name: DATA.mission.name, waypoints: f32(DATA.mission.waypoints),
    times: f32(DATA.mission.times), planned: f32(DATA.mission.planned) };

  // ---------- MuJoCo kinematics (mj_kinematics): quaternions are [w, x, y, z] ----------
  function qmul(a, b) {
    return [a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
      a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
      a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
      a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]];
  }
  function qrot(q, v) { // rotate v by unit quaternion q
    const r = qmul(qmul(q, [0, v[0], v[1], v[2]]), [q[0], -q[1], -q[2], -q[3]]);
    return [r[1], r[2], r[3]];
  }
  function qnorm(q) {
    const n = Math.hypot(q[0], q[1], q[2], q[3]) || 1;
    return [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
  }
  function axisAngle(axis, a) {
    const s = Math.sin(a / 2);
    return [Math.cos(a / 2), axis[0] * s, axis[1] * s, axis[2] * s];
  }
  function kinematics(q) { // q: nq positions -> [{pos, quat}] per body (world frame)
    const out = [{ pos: [0, 0, 0], quat: [1, 0, 0, 0] }];
    for (let b = 1; b < scene.bodies.length; b++) {
      const body = scene.bodies[b], parent = out[body.parent];
      let pos, quat;
      const j0 = body.joints[0];
      if (body.joints.length === 1 && j0.type === "free") {
        const a = j0.qposadr;
        pos = [q[a], q[a + 1], q[a + 2]];
        quat = qnorm([q[a + 3], q[a + 4], q[a + 5], q[a + 6]]);
      } else {
        const p = qrot(parent.quat, body.pos);
        pos = [p[0] + parent.pos[0], p[1] + parent.pos[1], p[2] + parent.pos[2]];
        quat = qmul(parent.quat, body.quat);
        for (const j of body.joints) {
          const a = j.qposadr, jp = qrot(quat, j.pos);
          const anchor = [jp[0] + pos[0], jp[1] + pos[1], jp[2] + pos[2]];
          if (j.type === "slide") {
            const ax = qrot(quat, j.axis), d = q[a] - scene.qpos0[a];
            pos = [pos[0] + ax[0] * d, pos[1] + ax[1] * d, pos[2] + ax[2] * d];
          } else {
            const loc = j.type === "ball" ? qnorm([q[a], q[a + 1], q[a + 2], q[a + 3]])
              : axisAngle(j.axis, q[a] - scene.qpos0[a]);
            quat = qmul(quat, loc);
            const v = qrot(quat, j.pos); // the joint anchor stays where it is
            pos = [anchor[0] - v[0], anchor[1] - v[1], anchor[2] - v[2]];
          }
        }
      }
      out.push({ pos, quat: qnorm(quat) });
    }
    return out;
  }

  // ---------- summary ----------
  const summary = document.getElementById("summary");
  for (const [k, v] of DATA.summary) {
    const tr = summary.insertRow(), a = tr.insertCell(), b = tr.insertCell();
    a.textContent = k; b.textContent = v;
  }

  // ---------- 3D ----------
  const T = window.THREE, host = document.getElementById("gl");
  let renderer = null, camera = null, world = null;
  const trackViews = [];
  let webgl = false;
  try {
    renderer = new T.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    webgl = true;
  } catch (e) {
    document.getElementById("glmsg").textContent = "WebGL unavailable: no 3D view (" + e.message + ")";
  }

  function geometry(g) {
    const s = g.size;
    let geo;
    switch (g.type) {
      case "box": return new T.BoxGeometry(2 * s[0], 2 * s[1], 2 * s[2]);
      case "sphere": return new T.SphereGeometry(s[0], 24, 16);
      case "ellipsoid": geo = new T.SphereGeometry(1, 24, 16); geo.scale(s[0], s[1], s[2]); return geo;
      case "cylinder": geo = new T.CylinderGeometry(s[0], s[0], 2 * s[1], 28); geo.rotateX(Math.PI / 2); return geo;
      case "capsule": geo = new T.CapsuleGeometry(s[0], 2 * s[1], 8, 24); geo.rotateX(Math.PI / 2); return geo;
      case "mesh": {
        geo = new T.BufferGeometry();
        geo.setAttribute("position", new T.Float32BufferAttribute(g.mesh.vertices, 3));
        geo.setIndex(g.mesh.faces);
        geo.computeVertexNormals();
        return geo;
      }
      default: return null; // planes: the floor grid stands for them
    }
  }
  function toThreeQuat(q) { return new T.Quaternion(q[1], q[2], q[3], q[0]); }
  function line(points, color, dashed) {
    const geo = new T.BufferGeometry().setFromPoints(points);
    const mat = dashed ? new T.LineDashedMaterial({ color, dashSize: 0.01, gapSize: 0.006 })
      : new T.LineBasicMaterial({ color });
    const l = new T.Line(geo, mat);
    if (dashed) l.computeLineDistances();
    return l;
  }
  function points3(arr) {
    const out = [];
    if (!arr) return out;
    for (let i = 0; i + 2 < arr.length; i += 3) out.push(new T.Vector3(arr[i], arr[i + 1], arr[i + 2]));
    return out;
  }

  if (webgl) {
    host.appendChild(renderer.domElement);
    world = new T.Scene();
    world.background = new T.Color(0xf2f3f5);
    camera = new T.PerspectiveCamera(45, 1, 0.01, 50);
    camera.up.set(0, 0, 1);
    world.add(new T.HemisphereLight(0xffffff, 0x8a8a80, 1.6));
    const sun = new T.DirectionalLight(0xffffff, 1.6);
    sun.position.set(1.2, -0.8, 2.0);
    world.add(sun);
    const grid = new T.GridHelper(2, 40, 0xb0b0b0, 0xd8d8d8);
    grid.rotateX(Math.PI / 2);
    world.add(grid);
    tracks.forEach((tr, ti) => {
      const root = new T.Group(), bodies = scene.bodies.map(() => new T.Group());
      bodies.forEach((g) => root.add(g));
      for (const g of scene.geoms) {
        if (ti > 0 && g.body === 0) continue; // one world (floor, table) for all tracks...
        const geo = geometry(g);
        if (!geo) continue;
        const rgba = tr.rgba || g.rgba;
        const mat = new T.MeshStandardMaterial({ color: new T.Color(rgba[0], rgba[1], rgba[2]),
          roughness: 0.65, metalness: 0.05, transparent: rgba[3] < 1, opacity: rgba[3],
          depthWrite: rgba[3] >= 1 });
        const mesh = new T.Mesh(geo, mat);
        mesh.position.set(g.pos[0], g.pos[1], g.pos[2]);
        mesh.quaternion.copy(toThreeQuat(g.quat));
        bodies[g.body].add(mesh);
      }
      let marker = null;
      if (tr.ee) {
        const color = tr.rgba ? new T.Color(tr.rgba[0], tr.rgba[1], tr.rgba[2]) : new T.Color(0xd62728);
        root.add(line(points3(tr.ee), color, false));
        marker = new T.Mesh(new T.SphereGeometry(0.006, 16, 12), new T.MeshBasicMaterial({ color }));
        root.add(marker);
      }
      world.add(root);
      trackViews.push({ root, bodies, marker });
    });
    if (mission) {
      world.add(line(points3(mission.planned), 0x555555, true));
      const wp = new T.MeshBasicMaterial({ color: 0x2ca02c });
      for (const p of points3(mission.waypoints)) {
        const m = new T.Mesh(new T.SphereGeometry(0.007, 16, 12), wp);
        m.position.copy(p);
        world.add(m);
      }
    }
    if (DATA.target) {
      const m = new T.Mesh(new T.SphereGeometry(0.01, 20, 14),
        new T.MeshBasicMaterial({ color: 0x2ca02c, transparent: true, opacity: 0.6 }));
      m.position.set(DATA.target[0], DATA.target[1], DATA.target[2]);
      world.add(m);
    }
    const legend = document.getElementById("legend3d");
    tracks.forEach((tr, i) => {
      const c = tr.rgba ? "rgba(" + tr.rgba.slice(0, 3).map((v) => Math.round(255 * v)).join(",") + ",0.8)" : "#888";
      legend.insertAdjacentHTML("beforeend", '<span style="background:' + c + '"></span>' + esc(tr.name));
    });
    if (mission) legend.insertAdjacentHTML("beforeend", '<span style="background:#2ca02c"></span>mission ' + esc(mission.name));
  }

  // A small orbit camera: drag to turn, shift-drag or right-drag to pan, wheel to zoom.
  const orbit = { az: -1.05, el: 0.5, dist: 1.0, target: new T.Vector3(0.1, 0, 0.12) };
  function frameAll() { // aim at the arm's reach, the paths and the waypoints
    if (!webgl) return;
    const shift = beside.checked ? BESIDE_OFFSET * (tracks.length - 1) : 0;
    const box = new T.Box3(new T.Vector3(-0.1, -0.25 - shift, 0), new T.Vector3(0.35, 0.25, 0.35));
    const add = (arr, dy) => { if (arr) for (let i = 0; i + 2 < arr.length; i += 3) box.expandByPoint(new T.Vector3(arr[i], arr[i + 1] + dy, arr[i + 2])); };
    tracks.forEach((tr, i) => add(tr.ee, beside.checked ? -BESIDE_OFFSET * i : 0));
    if (mission) add(mission.waypoints, 0);
    orbit.az = beside.checked ? -0.55 : -1.05; // side by side: the tracks left and right
    const sphere = box.getBoundingSphere(new T.Sphere());
    orbit.target.copy(sphere.center);
    const half = Math.min(camera.fov, camera.fov * camera.aspect) * Math.PI / 360;
    orbit.dist = 0.95 * sphere.radius / Math.sin(half);
  }
  function placeCamera() {
    if (!webgl) return;
    const ce = Math.cos(orbit.el);
    camera.position.set(orbit.target.x + orbit.dist * ce * Math.cos(orbit.az),
      orbit.target.y + orbit.dist * ce * Math.sin(orbit.az), orbit.target.z + orbit.dist * Math.sin(orbit.el));
    camera.lookAt(orbit.target);
  }
  function resize() {
    if (!webgl) return;
    const w = host.clientWidth || 640, h = host.clientHeight || 480;
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setSize(w, h, true);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
  if (webgl) {
    let drag = null;
    renderer.domElement.addEventListener("pointerdown", (e) => {
      drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 };
      renderer.domElement.setPointerCapture(e.pointerId);
    });
    renderer.domElement.addEventListener("pointermove", (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX; drag.y = e.clientY;
      if (drag.pan) {
        const right = new T.Vector3().subVectors(camera.position, orbit.target).cross(camera.up).normalize();
        orbit.target.addScaledVector(right, dx * orbit.dist * 0.0015);
        orbit.target.z += dy * orbit.dist * 0.0015;
      } else {
        orbit.az -= dx * 0.008;
        orbit.el = Math.max(-1.5, Math.min(1.5, orbit.el + dy * 0.008));
      }
      placeCamera(); draw3d();
    });
    renderer.domElement.addEventListener("pointerup", () => { drag = null; });
    renderer.domElement.addEventListener("contextmenu", (e) => e.preventDefault());
    renderer.domElement.addEventListener("wheel", (e) => {
      e.preventDefault();
      orbit.dist = Math.max(0.1, Math.min(10, orbit.dist * Math.exp(e.deltaY * 0.001)));
      placeCamera(); draw3d();
    }, { passive: false });
  }

  // ---------- plots ----------
  const plotHost = document.getElementById("plots");
  const plotViews = plots.map((p) => {
    const div = document.createElement("div");
    div.className = "plot";
    div.innerHTML = '<div class="head"><b></b><span></span></div><canvas></canvas><div class="readout"></div>';
    div.querySelector("b").textContent = p.title;
    div.querySelector(".head span").textContent = p.unit;
    plotHost.appendChild(div);
    let lo = Infinity, hi = -Infinity;
    for (const s of p.series) for (const v of s.v) if (Number.isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    if (!Number.isFinite(lo)) { lo = -1; hi = 1; }
    if (hi - lo < 1e-9) { lo -= 0.5; hi += 0.5; }
    const pad = 0.06 * (hi - lo);
    const canvas = div.querySelector("canvas");
    canvas.addEventListener("pointerdown", (e) => {
      const seek = (ev) => { const r = canvas.getBoundingClientRect(); setTime(t0 + (t1 - t0) * (ev.clientX - r.left) / r.width); };
      seek(e);
      canvas.setPointerCapture(e.pointerId);
      canvas.onpointermove = (ev) => { if (ev.buttons) seek(ev); };
    });
    return { p, canvas, readout: div.querySelector(".readout"), lo: lo - pad, hi: hi + pad, image: null };
  });
  function drawPlotBase(view) {
    const c = view.canvas, dpr = window.devicePixelRatio || 1;
    c.width = Math.max(50, Math.round(c.clientWidth * dpr)); c.height = Math.round(c.clientHeight * dpr);
    const g = c.getContext("2d"), W = c.width, H = c.height;
    g.clearRect(0, 0, W, H);
    const X = (t) => (t1 > t0 ? (t - t0) / (t1 - t0) : 0) * (W - 1);
    const Y = (v) => H - 1 - (v - view.lo) / (view.hi - view.lo) * (H - 1);
    g.strokeStyle = "#eee"; g.lineWidth = 1; g.fillStyle = "#999"; g.font = (10 * dpr) + "px sans-serif";
    for (let k = 0; k <= 4; k++) {
      const v = view.lo + (view.hi - view.lo) * k / 4, y = Y(v);
      g.beginPath(); g.moveTo(0, y); g.lineTo(W, y); g.stroke();
      g.fillText(v.toPrecision(3), 3, Math.min(H - 3, Math.max(10 * dpr, y - 2)));
    }
    view.p.series.forEach((s) => {
      g.strokeStyle = s.color; g.lineWidth = 1.2 * dpr; g.beginPath();
      g.setLineDash(s.dashed ? [5 * dpr, 3 * dpr] : []);
      let pen = false;
      for (let k = 0; k < s.t.length; k++) {
        const v = s.v[k];
        if (!Number.isFinite(v)) { pen = false; continue; }
        if (pen) g.lineTo(X(s.t[k]), Y(v)); else { g.moveTo(X(s.t[k]), Y(v)); pen = true; }
      }
      g.stroke();
    });
    g.setLineDash([]);
    view.image = g.getImageData(0, 0, W, H);
    view.X = X;
  }
  function valueAt(s, t) { // the series' value at its last point at or before t
    let a = 0, b = s.t.length - 1;
    if (t < s.t[0]) return NaN;
    while (a < b) { const m = (a + b + 1) >> 1; if (s.t[m] <= t + 1e-6) a = m; else b = m - 1; }
    return s.v[a];
  }
  function drawPlotCursor(view, t) {
    if (!view.image) drawPlotBase(view);
    const g = view.canvas.getContext("2d");
    g.putImageData(view.image, 0, 0);
    const x = view.X(t);
    g.strokeStyle = "#000"; g.lineWidth = 1; g.beginPath(); g.moveTo(x, 0); g.lineTo(x, view.canvas.height); g.stroke();
    const parts = view.p.series.map((s) => {
      const v = valueAt(s, t);
      return '<span><i style="background:' + s.color + '"></i>' + esc(s.name) + " " +
        (Number.isFinite(v) ? v.toFixed(3) : "-") + "</span>";
    });
    view.readout.innerHTML = parts.join("");
  }

  // ---------- timeline ----------
  const slider = document.getElementById("timeline"), clock = document.getElementById("clock");
  const beside = document.getElementById("beside");
  if (tracks.length < 2) document.getElementById("layoutbox").style.display = "none";
  let now = t0, frame = 0, poses = [];
  function nearestFrame(t) {
    let a = 0, b = nframes - 1;
    while (a < b) { const m = (a + b) >> 1; if (times[m] < t) a = m + 1; else b = m; }
    if (a > 0 && Math.abs(times[a - 1] - t) <= Math.abs(times[a] - t)) a -= 1;
    return a;
  }
  function qposAt(tr, f) { return Array.from(tr.qpos.subarray(f * nq, (f + 1) * nq)); }
  function draw3d() {
    if (!webgl) return;
    trackViews.forEach((v, i) => v.root.position.set(0, beside.checked ? -BESIDE_OFFSET * i : 0, 0));
    renderer.render(world, camera);
  }
  function setTime(t) {
    now = Math.max(t0, Math.min(t1, Number(t)));
    frame = nearestFrame(now);
    poses = tracks.map((tr) => kinematics(qposAt(tr, frame)));
    trackViews.forEach((v, i) => {
      poses[i].forEach((p, b) => { v.bodies[b].position.set(p.pos[0], p.pos[1], p.pos[2]); v.bodies[b].quaternion.copy(toThreeQuat(p.quat)); });
      const ee = tracks[i].ee;
      if (v.marker && ee) v.marker.position.set(ee[3 * frame], ee[3 * frame + 1], ee[3 * frame + 2]);
    });
    draw3d();
    plotViews.forEach((v) => drawPlotCursor(v, now));
    slider.value = String(Math.round(1e6 * (t1 > t0 ? (now - t0) / (t1 - t0) : 0)));
    clock.textContent = now.toFixed(3) + " / " + t1.toFixed(1) + " s";
    document.getElementById("rx150-state").textContent = JSON.stringify(state());
  }
  function state() {
    return {
      t: now, frame, frameTime: times[frame], frames: nframes, samples: DATA.samples, webgl,
      loadMs: window.rx150 ? window.rx150.loadMs : null,
      tracks: tracks.map((tr, i) => {
        const bodies = {};
        scene.bodies.forEach((b, k) => {
          const src = webgl ? trackViews[i].bodies[k].position : { x: poses[i][k].pos[0], y: poses[i][k].pos[1], z: poses[i][k].pos[2] };
          bodies[b.name] = [src.x, src.y, src.z];
        });
        return { name: tr.name, qpos: qposAt(tr, frame), bodies };
      }),
      plots: plotViews.map((v) => ({ title: v.p.title, values: Object.fromEntries(v.p.series.map((s) => [s.name, valueAt(s, now)])) })),
    };
  }
  slider.addEventListener("input", () => setTime(t0 + (t1 - t0) * Number(slider.value) / 1e6));
  beside.addEventListener("change", () => { frameAll(); placeCamera(); draw3d(); });
  let playing = false, last = 0;
  const playBtn = document.getElementById("play"), speed = document.getElementById("speed");
  function tick(ts) {
    if (!playing) return;
    if (last) setTime(now + (ts - last) / 1000 * Number(speed.value));
    last = ts;
    if (now >= t1) { playing = false; playBtn.innerHTML = "&#9654;"; return; }
    requestAnimationFrame(tick);
  }
  function play(on) {
    playing = on; last = 0; playBtn.innerHTML = on ? "&#10074;&#10074;" : "&#9654;";
    if (on) { if (now >= t1) setTime(t0); requestAnimationFrame(tick); }
  }
  playBtn.addEventListener("click", () => play(!playing));
  document.addEventListener("keydown", (e) => {
    if (e.code === "Space" && e.target.tagName !== "INPUT") { e.preventDefault(); play(!playing); }
  });
  window.addEventListener("resize", () => { resize(); draw3d(); plotViews.forEach((v) => { v.image = null; drawPlotCursor(v, now); }); });

  const query = new URLSearchParams(window.location.search);
  beside.checked = query.get("beside") === "1";
  resize(); frameAll(); placeCamera();
  window.rx150 = { setTime, state, kinematics, play, data: DATA, plots, times, ready: true,
    loadMs: performance.now() };
  setTime(query.has("t") ? Number(query.get("t")) : t0);
  if (query.get("play") === "1") play(true);
})();
