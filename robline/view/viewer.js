// robline view: the cell, the job and what calibration changed, drawn with three.js
// (the global RoblineThree, vendored: robline/view/vendor/three.min.js). The data is the
// JSON of robline/view/page.py (robline.view.page.scene_data): world is Z up, lengths in
// metres, poses row-major 4 x 4, the motion's poses per frame x y z qx qy qz qw.
// window.roblineView is the page's handle for tests and tools: ready, duration, time,
// setTime(t).
(function () {
  "use strict";
  const THREE = RoblineThree;
  const data = JSON.parse(document.getElementById("robline-data").textContent);
  const view = document.getElementById("view");

  // ---- decoding -------------------------------------------------------------------
  function bytes(b64) {
    const s = atob(b64);
    const out = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
    return out.buffer;
  }
  const f32 = (b64) => new Float32Array(bytes(b64));
  const f64 = (b64) => new Float64Array(bytes(b64));
  const u32 = (b64) => new Uint32Array(bytes(b64));
  function matrix(T) {
    const m = new THREE.Matrix4();
    m.set(...T); // Matrix4.set takes its elements row by row, as the data holds them
    return m;
  }

  // ---- renderer, camera, lights ---------------------------------------------------
  const renderer = new THREE.WebGLRenderer({ antialias: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  view.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf4f5f7);
  const camera = new THREE.PerspectiveCamera(40, 1, 0.005, 50);
  camera.up.set(0, 0, 1);
  const controls = new THREE.OrbitControls(camera, renderer.domElement);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8890a0, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.8);
  sun.position.set(1.5, -1.0, 3.0);
  scene.add(sun);

  // ---- layers -----------------------------------------------------------------------
  const layers = {};
  function layer(name, label, on) {
    const g = new THREE.Group();
    g.name = name;
    g.visible = on;
    scene.add(g);
    layers[name] = { group: g, label: label };
    return g;
  }
  const cellLayer = layer("cell", "robot and cell", true);
  const frameLayer = layer("frames", "frames", true);
  const calLayer = layer("calibration", "calibration: nominal / corrected (x" + data.magnify + ")", true);
  const mapLayer = layer("map", "local maps: the robot's error (x" + data.map_magnify + ")", true);
  const placeLayer = layer("placements", "placements (x" + data.placement_magnify + ")", true);

  // each drawn thing hangs from a parent: world, a robot joint or a part; joints and parts
  // exist once per layer so that a layer can be hidden on its own
  const movers = {}; // parent name -> list of groups (one per layer that uses it)
  function parentIn(root, name) {
    if (name === "world") return root;
    const key = root.name + "/" + name;
    let g = root.getObjectByName(key);
    if (!g) {
      g = new THREE.Group();
      g.name = key;
      root.add(g);
      (movers[name] = movers[name] || []).push(g);
    }
    return g;
  }
  const pickable = [];
  const robotMeshes = [];
  function named(obj, label) {
    obj.userData.label = label;
    pickable.push(obj);
    return obj;
  }

  // ---- shapes ---------------------------------------------------------------------------
  function geometry(shape) {
    const s = shape.size;
    if (shape.kind === "box") return new THREE.BoxGeometry(s[0], s[1], s[2]);
    if (shape.kind === "cylinder") {
      const g = new THREE.CylinderGeometry(s[0], s[0], s[1], 40);
      g.rotateX(Math.PI / 2); // three's cylinders stand on Y, robline's on Z
      return g;
    }
    if (shape.kind === "sphere") return new THREE.SphereGeometry(s[0], 32, 16);
    const g = new THREE.BufferGeometry();
    g.setAttribute("position", new THREE.BufferAttribute(f32(shape.positions), 3));
    g.setIndex(new THREE.BufferAttribute(u32(shape.index), 1));
    g.computeVertexNormals();
    return g;
  }
  function placed(obj, T) {
    obj.matrixAutoUpdate = false;
    obj.matrix.copy(matrix(T));
    return obj;
  }
  for (const v of data.visuals) {
    const c = v.color;
    const material = new THREE.MeshStandardMaterial({
      color: new THREE.Color(c[0], c[1], c[2]),
      opacity: c[3], transparent: c[3] < 1, roughness: 0.6, metalness: 0.1,
    });
    if (v.shape.kind === "mesh") material.side = THREE.DoubleSide; // meshes wound either way
    const mesh = placed(new THREE.Mesh(geometry(v.shape), material), v.T);
    parentIn(cellLayer, v.parent).add(named(mesh, v.name));
    if (v.kind === "link" || v.kind === "tool") robotMeshes.push(mesh);
  }

  // ---- frames -------------------------------------------------------------------------
  const FRAME_SIZE = 0.02;
  const allFrames = [];
  function axes(T, size, colors, label, root, parent) {
    const a = placed(new THREE.AxesHelper(size), T);
    if (colors) a.setColors(colors[0], colors[1], colors[2]);
    const dot = new THREE.Mesh(
      new THREE.SphereGeometry(size * 0.12, 12, 8),
      new THREE.MeshBasicMaterial({ color: 0x333333 })
    );
    a.add(named(dot, label));
    parentIn(root, parent).add(a);
    return a;
  }
  for (const f of data.frames) {
    const a = axes(f.T, f.name === "world" ? 0.1 : FRAME_SIZE, null, f.name + " (" + f.kind + ")", frameLayer, f.parent);
    a.visible = f.shown;
    allFrames.push(a);
  }

  // ---- what calibration changed -------------------------------------------------------
  const grey = new THREE.Color(0x9aa0a8);
  for (const c of data.corrections) {
    const text = c.name + " (" + c.kind + ", revision " + c.revision + "): moved " +
      c.shift_mm.toFixed(4) + " mm, " + c.turn_deg.toFixed(4) + " deg";
    axes(c.T_nominal, FRAME_SIZE * 1.2, [grey, grey, grey], c.name + " nominal", calLayer, c.parent);
    axes(c.T_shown, FRAME_SIZE * 1.2, null, text + " (drawn x" + data.magnify + ")", calLayer, c.parent);
    const p0 = new THREE.Vector3().setFromMatrixPosition(matrix(c.T_nominal));
    const p1 = new THREE.Vector3().setFromMatrixPosition(matrix(c.T_shown));
    const line = new THREE.Line(
      new THREE.BufferGeometry().setFromPoints([p0, p1]),
      new THREE.LineBasicMaterial({ color: 0xd0308a })
    );
    parentIn(calLayer, c.parent).add(line);
  }
  const ARROW = { seen: 0xe07b10, map: 0x2a6fdb, field: 0x8a5cc2 };
  for (const a of data.arrows) {
    const v = new THREE.Vector3(...a.vector);
    const len = v.length();
    if (len <= 0) continue;
    const origin = new THREE.Vector3(...a.start).add(new THREE.Vector3(0, 0, 0.0015));
    const arrow = new THREE.ArrowHelper(v.normalize(), origin, len, ARROW[a.kind] || 0x444444, Math.min(0.4 * len, 0.004), Math.min(0.25 * len, 0.0025));
    mapLayer.add(arrow);
    const tip = new THREE.Mesh(new THREE.SphereGeometry(0.0012, 8, 6), new THREE.MeshBasicMaterial({ color: ARROW[a.kind] || 0x444444 }));
    tip.position.copy(origin);
    mapLayer.add(named(tip, a.label));
  }
  for (const p of data.placements) {
    const M = data.placement_magnify;
    const g = placed(new THREE.Group(), p.T);
    const lift = new THREE.Matrix4().makeTranslation(0, 0, 0.0005);
    const color = !p.placed ? 0x888888 : p.met ? 0x1f9d55 : 0xd62828;
    const text = p.part + " in " + p.hole + ": " + (p.placed ? (1e3 * Math.hypot(p.dx, p.dy)).toFixed(4) + " mm" : "not placed") +
      (p.tolerance === null ? "" : " (tolerance " + (1e3 * p.tolerance).toFixed(4) + " mm)") + " drawn x" + M;
    if (p.tolerance !== null) {
      const r = p.tolerance * M;
      const ring = new THREE.Mesh(new THREE.RingGeometry(0.92 * r, r, 64), new THREE.MeshBasicMaterial({ color: 0x1d232b, side: THREE.DoubleSide }));
      ring.applyMatrix4(lift);
      g.add(ring);
    }
    if (p.placed) {
      const dot = new THREE.Mesh(new THREE.CircleGeometry(0.0012, 24), new THREE.MeshBasicMaterial({ color: color, side: THREE.DoubleSide }));
      dot.position.set(p.dx * M, p.dy * M, 0.0007);
      g.add(named(dot, text));
    }
    const centre = new THREE.Mesh(new THREE.CircleGeometry(0.0005, 12), new THREE.MeshBasicMaterial({ color: 0x1d232b, side: THREE.DoubleSide }));
    centre.position.set(0, 0, 0.0006);
    g.add(named(centre, text));
    placeLayer.add(g);
  }

  // ---- the panel ----------------------------------------------------------------------
  document.getElementById("title").textContent = data.title;
  document.getElementById("subtitle").textContent = "robot " + data.robot + ", cell " + data.cell + ", revision " + data.revision;
  const layerBox = document.getElementById("layers");
  function checkbox(text, on, change) {
    const label = document.createElement("label");
    const box = document.createElement("input");
    box.type = "checkbox";
    box.checked = on;
    box.addEventListener("change", () => { change(box.checked); render(); });
    label.append(box, " " + text);
    layerBox.appendChild(label);
    return box;
  }
  for (const name of Object.keys(layers)) {
    const l = layers[name];
    checkbox(l.label, l.group.visible, (on) => { l.group.visible = on; });
  }
  checkbox("every frame", false, (on) => {
    allFrames.forEach((a, i) => { a.visible = on || data.frames[i].shown; });
  });
  document.getElementById("legend").innerHTML =
    '<span class="sw" style="background:#9aa0a8"></span>nominal frame ' +
    '<span class="sw" style="background:#d0308a"></span>to corrected<br>' +
    '<span class="sw" style="background:#e07b10"></span>error seen ' +
    '<span class="sw" style="background:#2a6fdb"></span>map at the looks ' +
    '<span class="sw" style="background:#8a5cc2"></span>map field<br>' +
    '<span class="sw" style="background:#1f9d55"></span>placed within ' +
    '<span class="sw" style="background:#d62828"></span>outside the tolerance circle';

  // ---- the motion -----------------------------------------------------------------------
  const motion = data.motion;
  const times = motion ? f64(motion.t) : new Float64Array([0]);
  const poses = motion ? f32(motion.poses) : null;
  const J = motion ? motion.joints.length : 0;
  const duration = times[times.length - 1];
  const jointIndex = {};
  if (motion) motion.joints.forEach((j, k) => { jointIndex["joint:" + j] = k; });
  const qa = new THREE.Quaternion(), qb = new THREE.Quaternion();
  const pa = new THREE.Vector3(), pb = new THREE.Vector3();
  const jointMatrix = {};
  function frameAt(t) {
    let lo = 0, hi = times.length - 1;
    if (t <= times[0]) return [0, 0, 0];
    if (t >= times[hi]) return [hi, hi, 0];
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (times[mid] <= t) lo = mid; else hi = mid;
    }
    return [lo, hi, (t - times[lo]) / (times[hi] - times[lo])];
  }
  function jointPose(k, i, j, s, out) {
    const a = (i * J + k) * 7, b = (j * J + k) * 7;
    pa.set(poses[a], poses[a + 1], poses[a + 2]);
    pb.set(poses[b], poses[b + 1], poses[b + 2]);
    qa.set(poses[a + 3], poses[a + 4], poses[a + 5], poses[a + 6]);
    qb.set(poses[b + 3], poses[b + 4], poses[b + 5], poses[b + 6]);
    pa.lerp(pb, s);
    qa.slerp(qb, s);
    return out.compose(pa, qa, new THREE.Vector3(1, 1, 1));
  }
  function setPose(name, m) {
    for (const g of movers[name] || []) {
      g.matrixAutoUpdate = false;
      g.matrix.copy(m);
      g.matrixWorldNeedsUpdate = true;
    }
  }
  const partPhases = motion ? motion.parts : {};
  let current = 0;
  function setTime(t) {
    current = Math.min(Math.max(t, 0), duration);
    if (motion) {
      const [i, j, s] = frameAt(current);
      for (const name of Object.keys(jointIndex)) {
        const m = jointPose(jointIndex[name], i, j, s, jointMatrix[name] || (jointMatrix[name] = new THREE.Matrix4()));
        setPose(name, m);
      }
    }
    for (const part of Object.keys(data.parts)) {
      const phases = partPhases[part] || [{ start: 0, T: data.parts[part], joint: null }];
      let ph = phases[0];
      for (const p of phases) if (p.start <= current) ph = p;
      const m = matrix(ph.T);
      if (ph.joint !== null && jointMatrix["joint:" + ph.joint]) m.premultiply(jointMatrix["joint:" + ph.joint]);
      setPose("part:" + part, m);
    }
    showClock();
    render();
  }

  // ---- the timeline -----------------------------------------------------------------------
  const scrub = document.getElementById("scrub");
  const play = document.getElementById("play");
  const speed = document.getElementById("speed");
  const clock = document.getElementById("clock");
  const labelBox = document.getElementById("label");
  scrub.max = String(duration);
  scrub.step = String(Math.max(duration / 20000, 0.001));
  const steps = motion ? motion.steps : [];
  function stepAt(t) {
    let found = null;
    for (const s of steps) if (s.start <= t) found = s;
    return found;
  }
  function showClock() {
    clock.textContent = current.toFixed(2) + " / " + duration.toFixed(2) + " s";
    const s = stepAt(current);
    labelBox.textContent = s ? "step " + s.index + ": " + s.label : (motion ? "" : "the cell at rest (no motion given)");
    scrub.value = String(current);
  }
  const STEP_COLORS = ["#d9dee7", "#c3cad6"];
  const stepBox = document.getElementById("steps");
  steps.forEach((s, n) => {
    const d = document.createElement("div");
    d.style.left = (100 * s.start / (duration || 1)) + "%";
    d.style.width = Math.max(100 * (s.end - s.start) / (duration || 1), 0.05) + "%";
    d.style.background = STEP_COLORS[n % 2];
    d.title = "step " + s.index + ": " + s.label;
    stepBox.appendChild(d);
  });
  const MARK_COLORS = { pick: "#1f9d55", place: "#2a6fdb", touch: "#d62828" };
  const markBox = document.getElementById("marks");
  for (const m of motion ? motion.marks : []) {
    const d = document.createElement("div");
    d.className = "mark " + m.kind;
    d.style.left = (100 * m.time / (duration || 1)) + "%";
    d.style.background = MARK_COLORS[m.kind] || "#444";
    d.title = m.time.toFixed(2) + " s " + m.label;
    markBox.appendChild(d);
  }
  scrub.addEventListener("input", () => { stop(); setTime(parseFloat(scrub.value)); });
  let playing = false, last = 0;
  function stop() { playing = false; play.textContent = "Play"; }
  play.addEventListener("click", () => {
    if (playing) { stop(); return; }
    if (current >= duration) setTime(0);
    playing = true;
    play.textContent = "Pause";
    last = performance.now();
    requestAnimationFrame(tick);
  });
  function tick(now) {
    if (!playing) return;
    const dt = (now - last) / 1000;
    last = now;
    setTime(current + dt * parseFloat(speed.value));
    if (current >= duration) { stop(); return; }
    requestAnimationFrame(tick);
  }
  window.addEventListener("keydown", (e) => {
    if (e.target && e.target.tagName === "SELECT") return;
    if (e.code === "Space") { e.preventDefault(); play.click(); }
  });

  // ---- hover names ------------------------------------------------------------------------
  const tip = document.getElementById("tip");
  const ray = new THREE.Raycaster();
  const mouse = new THREE.Vector2();
  renderer.domElement.addEventListener("pointermove", (e) => {
    const r = renderer.domElement.getBoundingClientRect();
    mouse.set(((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1);
    ray.setFromCamera(mouse, camera);
    const visible = pickable.filter((o) => { let p = o; while (p) { if (!p.visible) return false; p = p.parent; } return true; });
    const hit = ray.intersectObjects(visible, false)[0];
    if (hit) {
      tip.textContent = hit.object.userData.label;
      tip.style.left = (e.clientX + 12) + "px";
      tip.style.top = (e.clientY + 12) + "px";
      tip.style.display = "block";
    } else {
      tip.style.display = "none";
    }
  });

  // ---- size, first view, render --------------------------------------------------------------
  function render() { renderer.render(scene, camera); }
  function resize() {
    const w = view.clientWidth, h = view.clientHeight;
    renderer.setSize(w, h);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
    render();
  }
  window.addEventListener("resize", resize);
  controls.addEventListener("change", render);
  setTime(0);
  scene.updateMatrixWorld(true);
  // the first view: the robot and everything smaller than a table
  const box = new THREE.Box3();
  cellLayer.traverse((o) => {
    if (!o.isMesh) return;
    const b = new THREE.Box3().setFromObject(o);
    if (b.getSize(new THREE.Vector3()).length() < 0.6 || robotMeshes.includes(o)) box.union(b);
  });
  const centre = box.getCenter(new THREE.Vector3());
  const size = box.getSize(new THREE.Vector3()).length() || 1;
  controls.target.copy(centre);
  camera.position.copy(centre).add(new THREE.Vector3(0.5, -0.8, 0.55).normalize().multiplyScalar(1.35 * size));
  camera.near = size / 500;
  camera.far = size * 20;
  controls.update();
  resize();
  // where things are on the page [CSS px]: the robot's box, a named thing's centre
  function onPage(p) {
    const r = renderer.domElement.getBoundingClientRect();
    const v = p.clone().project(camera);
    return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
  }
  function robotBox() {
    scene.updateMatrixWorld(true);
    const b = new THREE.Box3();
    for (const m of robotMeshes) b.expandByObject(m);
    const xs = [], ys = [];
    for (let i = 0; i < 8; i++) {
      const c = new THREE.Vector3(i & 1 ? b.max.x : b.min.x, i & 2 ? b.max.y : b.min.y, i & 4 ? b.max.z : b.min.z);
      const [x, y] = onPage(c);
      xs.push(x); ys.push(y);
    }
    return [Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys)];
  }
  function centreOf(label) {
    scene.updateMatrixWorld(true);
    const o = pickable.find((p) => p.userData.label === label);
    return o ? onPage(new THREE.Box3().setFromObject(o).getCenter(new THREE.Vector3())) : null;
  }
  window.roblineView = {
    ready: true,
    robotBox: robotBox,
    centreOf: centreOf,
    duration: duration,
    get time() { return current; },
    setTime: setTime,
    steps: steps.length,
    marks: motion ? motion.marks.length : 0,
  };
})();
