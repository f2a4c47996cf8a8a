/*
 * embodied-pose: the interactive 3D view of report.html (a classic script, so the page works from file://).
 *
 * Needs window.THREE (viewer/three.js, loaded first) and the page elements of
 * embodied_pose.render.viewer.viewer_section: #ep-viewer with the canvas, #ep-viewer-play, #ep-viewer-slider,
 * #ep-viewer-frame, and the data in <script type="application/json" id="ep-view-data"> (viewer_data: world
 * frame z up, metres; joints in integer millimetres).
 *
 * Draws the floor, the scene's primitives, the camera frustum, the pelvis trajectory and the body of the
 * current frame (a capsule per bone, a sphere per joint; frames that were coasted or failed in another
 * colour). Renders on demand: after a frame change, an orbit / pan / zoom, a resize, and in the play loop.
 *
 * With <video id="ep-overlay-video"> (overlay.mp4) on the page, the video's frame k = floor(currentTime * fps)
 * is shown beside it (#ep-overlay-frame) and the view follows it while the video plays or is seeked; the
 * slider seeks the video (to the middle of frame k); Play / Pause play and pause the video. Without a video
 * (or when the browser refuses to play it) the view plays on its own clock at the result's frame rate.
 *
 * For tests: window.epViewer = {ready, frames, fps, setFrame(k), frame(), play(), pause(), playing(),
 * projectJoint(j) -> [x, y] CSS pixels of joint j of the current frame from the canvas's top-left corner,
 * renderedFrame (the frame of the last render), renders (how many renders)}.
 */
(function () {
  'use strict';

  var COLORS = {
    background: 0xf3f4f6,
    floor: 0xe4e4e0,
    gridMajor: 0x9a9a9a,
    gridMinor: 0xc4c4c4,
    primitive: 0x8fa7bf,
    primitiveEdge: 0x4d6680,
    body: 0xe0782e,        // the legend's .ep-body in report.html
    unobserved: 0x8a84d6,  // .ep-unobserved
    trajectory: 0x2e8b57,  // .ep-trajectory
    trajectoryUnobserved: 0xb0b0b0,
    camera: 0x333333       // .ep-camera
  };
  var FOV_DEG = 45;

  function $(id) { return document.getElementById(id); }

  function clamp(x, lo, hi) { return Math.min(hi, Math.max(lo, x)); }

  function showMessage(text) {
    var el = $('ep-viewer-message');
    if (el) { el.textContent = text; }
  }

  // ---------------------------------------------------------------------------------------------- data

  /** The frame data as typed arrays: joints (T*24*3 metres, NaN where missing) and pelvis path. */
  function unpack(data) {
    var n = data.joints_mm.length;
    var joints = new Float32Array(n);
    for (var i = 0; i < n; i++) {
      var v = data.joints_mm[i];
      joints[i] = v === null ? NaN : v / 1000;
    }
    var m = data.trajectory_mm.length;
    var path = new Float32Array(m);
    for (var k = 0; k < m; k++) {
      var p = data.trajectory_mm[k];
      path[k] = p === null ? NaN : p / 1000;
    }
    return { joints: joints, path: path, joint_count: data.parents.length };
  }

  /** A THREE.Matrix4 from a centre (3,) and a row-major rotation (3, 3) local -> world. */
  function poseMatrix(center, rotation) {
    var r = rotation;
    return new THREE.Matrix4().set(
      r[0][0], r[0][1], r[0][2], center[0],
      r[1][0], r[1][1], r[1][2], center[1],
      r[2][0], r[2][1], r[2][2], center[2],
      0, 0, 0, 1);
  }

  /** Axis-aligned bounds [lo (3,), hi (3,)] of the finite pelvis positions and the primitives. */
  function sceneBounds(data, frames) {
    var lo = [Infinity, Infinity, Infinity];
    var hi = [-Infinity, -Infinity, -Infinity];
    function add(x, y, z, pad) {
      if (!(isFinite(x) && isFinite(y) && isFinite(z))) { return; }
      var p = [x, y, z];
      for (var a = 0; a < 3; a++) {
        lo[a] = Math.min(lo[a], p[a] - pad);
        hi[a] = Math.max(hi[a], p[a] + pad);
      }
    }
    for (var k = 0; k < frames.path.length; k += 3) {
      add(frames.path[k], frames.path[k + 1], frames.path[k + 2], 0);
    }
    data.primitives.forEach(function (prim) {
      var c = prim.center;
      var pad = prim.half_size ? Math.hypot(prim.half_size[0], prim.half_size[1], prim.half_size[2])
        : (prim.radius || 0) + (prim.half_height || prim.half_length || 0);
      add(c[0], c[1], c[2], pad);
    });
    add(data.camera.center[0], data.camera.center[1], data.camera.center[2], 0);
    if (!isFinite(lo[0])) { lo = [-1, -1, 0]; hi = [1, 1, 2]; }
    return [lo, hi];
  }

  // ---------------------------------------------------------------------------------------------- scene

  function addFloor(scene, bounds) {
    var lo = bounds[0], hi = bounds[1];
    var x0 = Math.floor(lo[0]) - 1, x1 = Math.ceil(hi[0]) + 1;
    var y0 = Math.floor(lo[1]) - 1, y1 = Math.ceil(hi[1]) + 1;
    var size = Math.max(x1 - x0, y1 - y0);
    var cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    var plane = new THREE.Mesh(new THREE.PlaneGeometry(size, size),
      new THREE.MeshStandardMaterial({ color: COLORS.floor, roughness: 1, metalness: 0 }));
    plane.position.set(cx, cy, -0.002);
    scene.add(plane);
    var grid = new THREE.GridHelper(size, size, COLORS.gridMajor, COLORS.gridMinor);  // 1 m squares, in x-z
    grid.rotation.x = Math.PI / 2;  // into the floor plane x-y
    grid.position.set(cx, cy, 0);
    scene.add(grid);
  }

  function primitiveGeometry(prim) {
    var g;
    if (prim.kind === 'box') {
      g = new THREE.BoxGeometry(2 * prim.half_size[0], 2 * prim.half_size[1], 2 * prim.half_size[2]);
    } else if (prim.kind === 'cylinder') {
      g = new THREE.CylinderGeometry(prim.radius, prim.radius, 2 * prim.half_height, 32);
      g.rotateX(Math.PI / 2);  // three's cylinder axis is y; ours is the local z
    } else if (prim.kind === 'sphere') {
      g = new THREE.SphereGeometry(prim.radius, 32, 16);
    } else if (prim.kind === 'capsule') {
      g = new THREE.CapsuleGeometry(prim.radius, 2 * prim.half_length, 8, 24);
      g.rotateX(Math.PI / 2);  // y -> z, the local axis from a to b
    }
    return g;
  }

  function addPrimitives(scene, primitives) {
    var material = new THREE.MeshStandardMaterial({
      color: COLORS.primitive, roughness: 0.9, metalness: 0, transparent: true, opacity: 0.45, depthWrite: false,
      side: THREE.DoubleSide
    });
    var edges = new THREE.LineBasicMaterial({ color: COLORS.primitiveEdge, transparent: true, opacity: 0.7 });
    primitives.forEach(function (prim) {
      var geometry = primitiveGeometry(prim);
      if (!geometry) { return; }
      var group = new THREE.Group();
      group.add(new THREE.Mesh(geometry, material));
      group.add(new THREE.LineSegments(new THREE.EdgesGeometry(geometry, 25), edges));
      group.matrixAutoUpdate = false;
      group.matrix.copy(poseMatrix(prim.center, prim.rotation));
      group.name = prim.name || prim.kind;
      scene.add(group);
    });
  }

  function addCamera(scene, cam) {
    var c = cam.center, k = cam.corners;
    var points = [];
    function segment(a, b) { points.push(a[0], a[1], a[2], b[0], b[1], b[2]); }
    for (var i = 0; i < 4; i++) {
      segment(c, k[i]);
      segment(k[i], k[(i + 1) % 4]);
    }
    // a triangle on the image's top edge shows which way is up in the picture
    function lerp(a, b, s) { return [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2])]; }
    var left = lerp(k[0], k[1], 0.3), right = lerp(k[0], k[1], 0.7), mid = lerp(k[0], k[1], 0.5);
    var up = [k[0][0] - k[3][0], k[0][1] - k[3][1], k[0][2] - k[3][2]];
    var apex = [mid[0] + 0.25 * up[0], mid[1] + 0.25 * up[1], mid[2] + 0.25 * up[2]];
    segment(left, apex);
    segment(apex, right);
    var geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.Float32BufferAttribute(points, 3));
    scene.add(new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: COLORS.camera })));
    var dot = new THREE.Mesh(new THREE.SphereGeometry(0.04, 12, 8), new THREE.MeshBasicMaterial({ color: COLORS.camera }));
    dot.position.set(c[0], c[1], c[2]);
    scene.add(dot);
  }

  function addTrajectory(scene, path, unobserved) {
    var n = path.length / 3;
    var positions = [], colors = [];
    var seen = new THREE.Color(COLORS.trajectory), unseen = new THREE.Color(COLORS.trajectoryUnobserved);
    for (var k = 0; k < n; k++) {
      var x = path[3 * k], y = path[3 * k + 1], z = path[3 * k + 2];
      if (!(isFinite(x) && isFinite(y) && isFinite(z))) { continue; }
      positions.push(x, y, z);
      var color = unobserved[k] ? unseen : seen;
      colors.push(color.r, color.g, color.b);
    }
    if (positions.length < 6) { return; }
    var geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
    geometry.setAttribute('color', new THREE.Float32BufferAttribute(colors, 3));
    scene.add(new THREE.Line(geometry, new THREE.LineBasicMaterial({ vertexColors: true })));
  }

  /** The body: a capsule per bone (parent -> joint) and a sphere per joint, sharing one material. */
  function makeBody(scene, data, frames) {
    var parents = data.parents, radius = data.radius, J = frames.joint_count, T = data.frames;
    var material = new THREE.MeshStandardMaterial({ color: COLORS.body, roughness: 0.55, metalness: 0 });
    var group = new THREE.Group();
    var bones = [], spheres = [];
    var unitSphere = new THREE.SphereGeometry(1, 20, 14);
    for (var j = 0; j < J; j++) {
      var sphere = new THREE.Mesh(unitSphere, material);
      sphere.scale.setScalar(Math.max(radius[j], 0.005));
      group.add(sphere);
      spheres.push(sphere);
      var p = parents[j];
      if (p < 0) { bones.push(null); continue; }
      // the bones are rigid: build each capsule at its median length and stretch it a little where needed
      var lengths = [];
      for (var k = 0; k < T; k += Math.max(1, Math.floor(T / 200))) {
        var a = 3 * (k * J + p), b = 3 * (k * J + j);
        var len = Math.hypot(frames.joints[b] - frames.joints[a], frames.joints[b + 1] - frames.joints[a + 1],
          frames.joints[b + 2] - frames.joints[a + 2]);
        if (isFinite(len)) { lengths.push(len); }
      }
      lengths.sort(function (u, v) { return u - v; });
      var rest = Math.max(lengths.length ? lengths[Math.floor(lengths.length / 2)] : 0.1, 1e-3);
      var mesh = new THREE.Mesh(new THREE.CapsuleGeometry(Math.max(radius[p], 0.005), rest, 6, 16), material);
      mesh.userData.rest = rest;
      group.add(mesh);
      bones.push(mesh);
    }
    scene.add(group);

    var yAxis = new THREE.Vector3(0, 1, 0);
    var a3 = new THREE.Vector3(), b3 = new THREE.Vector3(), d3 = new THREE.Vector3();
    /** Put the body in frame k's pose (hidden where a joint is missing). */
    function pose(k) {
      var base = 3 * k * J, js = frames.joints;
      var ok = true;
      for (var i = 0; i < 3 * J; i++) { if (!isFinite(js[base + i])) { ok = false; break; } }
      group.visible = ok;
      if (!ok) { return; }
      material.color.setHex(data.unobserved[k] ? COLORS.unobserved : COLORS.body);
      for (var j = 0; j < J; j++) {
        var q = base + 3 * j;
        spheres[j].position.set(js[q], js[q + 1], js[q + 2]);
        var bone = bones[j];
        if (!bone) { continue; }
        var r = base + 3 * parents[j];
        a3.set(js[r], js[r + 1], js[r + 2]);
        b3.set(js[q], js[q + 1], js[q + 2]);
        d3.subVectors(b3, a3);
        var len = d3.length();
        bone.visible = len > 1e-6;
        if (!bone.visible) { continue; }
        bone.position.addVectors(a3, b3).multiplyScalar(0.5);
        bone.quaternion.setFromUnitVectors(yAxis, d3.divideScalar(len));
        bone.scale.set(1, len / bone.userData.rest, 1);
      }
    }
    return { pose: pose };
  }

  // ---------------------------------------------------------------------------------------------- viewer

  function start() {
    var root = $('ep-viewer'), canvas = $('ep-viewer-canvas'), dataEl = $('ep-view-data');
    if (!root || !canvas || !dataEl) { return; }
    if (!window.THREE) {
      showMessage('The 3D view needs viewer/three.js next to this page.');
      return;
    }
    var data = JSON.parse(dataEl.textContent);
    var T = data.frames, fps = data.fps;
    if (!(T >= 1 && fps > 0)) {
      showMessage('The result has no frames to show.');
      return;
    }
    var playButton = $('ep-viewer-play'), slider = $('ep-viewer-slider'), label = $('ep-viewer-frame');
    var video = $('ep-overlay-video'), videoLabel = $('ep-overlay-frame');

    var renderer;
    try {
      renderer = new THREE.WebGLRenderer({ canvas: canvas, antialias: true, preserveDrawingBuffer: true });
    } catch (err) {
      showMessage('The 3D view needs WebGL, which this browser does not provide (' + err.message + ').');
      window.epViewer = { ready: false, error: String(err.message) };
      return;
    }
    renderer.setPixelRatio(window.devicePixelRatio || 1);

    var frames = unpack(data);
    var scene = new THREE.Scene();
    scene.background = new THREE.Color(COLORS.background);
    var bounds = sceneBounds(data, frames);
    var center = [(bounds[0][0] + bounds[1][0]) / 2, (bounds[0][1] + bounds[1][1]) / 2];

    var hemi = new THREE.HemisphereLight(0xffffff, 0x8d8d80, 2.0);
    hemi.position.set(0, 0, 1);  // sky above (three's default sky direction is +y)
    scene.add(hemi);
    var sun = new THREE.DirectionalLight(0xffffff, 2.0);
    sun.position.set(center[0] + 3, center[1] - 4, 8);
    sun.target.position.set(center[0], center[1], 0);
    scene.add(sun);
    scene.add(sun.target);

    if (data.floor) { addFloor(scene, bounds); }
    addPrimitives(scene, data.primitives);
    addCamera(scene, data.camera);
    addTrajectory(scene, frames.path, data.unobserved);
    var body = makeBody(scene, data, frames);

    // ---- the view camera: orbits a target, z up
    var camera = new THREE.PerspectiveCamera(FOV_DEG, 16 / 9, 0.05, 500);
    camera.up.set(0, 0, 1);  // the world is z up
    var orbit = initialOrbit();

    /** Look at the pelvis trajectory's middle from the real camera's side, above, framing the whole path. */
    function initialOrbit() {
      var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
      for (var k = 0; k < frames.path.length; k += 3) {
        for (var a = 0; a < 3; a++) {
          var v = frames.path[k + a];
          if (isFinite(v)) { lo[a] = Math.min(lo[a], v); hi[a] = Math.max(hi[a], v); }
        }
      }
      if (!isFinite(lo[0])) { lo = [-1, -1, 0.9]; hi = [1, 1, 0.9]; }
      var target = new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 0.6);
      var c = data.camera.center;
      var dx = target.x - c[0], dy = target.y - c[1];
      var toTarget = Math.hypot(dx, dy);
      var azimuth = toTarget > 1e-3 ? Math.atan2(-dy, -dx) : Math.atan2(-data.camera.forward[1], -data.camera.forward[0]);
      var extent = Math.hypot(hi[0] - lo[0], hi[1] - lo[1]) / 2 + 0.6;  // + the body around the pelvis
      var fit = extent / Math.tan((FOV_DEG / 2) * Math.PI / 180);
      var distance = Math.max(fit, Math.min(toTarget + 2.0, 2 * fit));  // the real camera in view if near
      var elevation = 0.5;
      return { target: target, azimuth: azimuth, elevation: elevation, distance: distance,
               home: { target: target.clone(), azimuth: azimuth, elevation: elevation, distance: distance } };
    }

    function placeCamera() {
      var ce = Math.cos(orbit.elevation);
      camera.position.set(
        orbit.target.x + orbit.distance * ce * Math.cos(orbit.azimuth),
        orbit.target.y + orbit.distance * ce * Math.sin(orbit.azimuth),
        orbit.target.z + orbit.distance * Math.sin(orbit.elevation));
      camera.lookAt(orbit.target);
      camera.updateMatrixWorld();
    }

    function resize() {
      var w = Math.max(1, canvas.clientWidth), h = Math.max(1, canvas.clientHeight);
      renderer.setSize(w, h, false);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
    }

    // ---- rendering
    var current = 0;
    var api = { ready: false, frames: T, fps: fps, renderedFrame: -1, renders: 0 };
    function render() {
      placeCamera();
      renderer.render(scene, camera);
      api.renderedFrame = current;
      api.renders += 1;
      api.ready = true;
    }
    var pending = false;
    function requestRender() {
      if (pending) { return; }
      pending = true;
      requestAnimationFrame(function () { pending = false; render(); });
    }

    function frameText(k) { return 'frame ' + k + ' / ' + T; }

    /** Show frame k (clamped): pose the body, update the slider and the label, render now. */
    function setFrame(k) {
      k = clamp(Math.round(Number(k)) || 0, 0, T - 1);
      current = k;
      body.pose(k);
      slider.value = String(k);
      label.textContent = frameText(k);
      render();
      return k;
    }

    // ---- the overlay video: its frame drives the view while it plays or is seeked
    function videoFrame(seconds) { return clamp(Math.floor(seconds * fps + 1e-3), 0, T - 1); }
    function followVideo(seconds) {
      var k = videoFrame(seconds);
      if (videoLabel) { videoLabel.textContent = frameText(k); }
      if (k !== current) { setFrame(k); }
    }
    function seekVideo(k) {
      if (video && video.readyState >= 1) { video.currentTime = (k + 0.5) / fps; }
    }
    if (video) {
      var onTime = function () { if (!video.seeking) { followVideo(video.currentTime); } };
      ['timeupdate', 'seeked', 'pause', 'loadeddata'].forEach(function (name) { video.addEventListener(name, onTime); });
      video.addEventListener('loadedmetadata', function () {  // a frame chosen before the video was ready wins
        if (current !== videoFrame(video.currentTime)) { seekVideo(current); } else { onTime(); }
      });
      video.addEventListener('play', function () { stopClock(); playButton.textContent = 'Pause'; });
      video.addEventListener('pause', function () { if (!clock) { playButton.textContent = 'Play'; } });
      video.addEventListener('ended', function () { playButton.textContent = 'Play'; });
      if (typeof video.requestVideoFrameCallback === 'function') {
        var onVideoFrame = function (now, meta) {  // the frame on screen, while playing (paused: currentTime)
          if (!video.seeking && !video.paused) { followVideo(meta.mediaTime); }
          video.requestVideoFrameCallback(onVideoFrame);
        };
        video.requestVideoFrameCallback(onVideoFrame);
      }
      if (videoLabel) { videoLabel.textContent = frameText(videoFrame(video.currentTime || 0)); }
    }

    // ---- the own clock (no video, or a video the browser will not play)
    var clock = null;
    function tick(now) {
      if (!clock) { return; }
      var k = (clock.frame + Math.floor(Math.max(0, now - clock.start) * fps / 1000)) % T;
      if (k !== current) { setFrame(k); }
      clock.request = requestAnimationFrame(tick);
    }
    function startClock() {
      if (clock) { return; }
      clock = { frame: current, start: performance.now(), request: 0 };
      clock.request = requestAnimationFrame(tick);
      playButton.textContent = 'Pause';
    }
    function stopClock() {
      if (!clock) { return; }
      cancelAnimationFrame(clock.request);
      clock = null;
      playButton.textContent = 'Play';
    }
    function videoPlaying() { return !!video && !video.paused && !video.ended; }
    function play() {
      if (clock || videoPlaying()) { return; }
      if (video && video.readyState >= 1) {
        if (video.ended || videoFrame(video.currentTime) !== current) { video.currentTime = (current + 0.5) / fps; }
        var started = video.play();
        if (started && typeof started.catch === 'function') { started.catch(function () { startClock(); }); }
      } else {
        startClock();
      }
    }
    function pause() {
      stopClock();
      if (videoPlaying()) { video.pause(); }
    }

    // ---- controls
    playButton.addEventListener('click', function () { if (clock || videoPlaying()) { pause(); } else { play(); } });
    slider.addEventListener('input', function () {
      if (clock) { stopClock(); }
      var k = setFrame(slider.value);
      seekVideo(k);
    });
    canvas.addEventListener('keydown', function (event) {
      if (event.key === ' ') { playButton.click(); }
      else if (event.key === 'ArrowRight' || event.key === 'ArrowLeft') {
        pause();
        seekVideo(setFrame(current + (event.key === 'ArrowRight' ? 1 : -1)));
      } else { return; }
      event.preventDefault();
    });

    // mouse / touch: drag to orbit, right-drag or shift-drag to pan, wheel to zoom, double-click to reset
    var drag = null;
    canvas.addEventListener('pointerdown', function (event) {
      drag = { x: event.clientX, y: event.clientY, pan: event.button === 2 || event.shiftKey };
      canvas.setPointerCapture(event.pointerId);
    });
    canvas.addEventListener('pointermove', function (event) {
      if (!drag) { return; }
      var dx = event.clientX - drag.x, dy = event.clientY - drag.y;
      drag.x = event.clientX;
      drag.y = event.clientY;
      if (drag.pan) {
        var scale = 2 * orbit.distance * Math.tan((FOV_DEG / 2) * Math.PI / 180) / Math.max(1, canvas.clientHeight);
        var right = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 0);
        var up = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 1);
        orbit.target.addScaledVector(right, -dx * scale).addScaledVector(up, dy * scale);
      } else {
        orbit.azimuth -= dx * 0.008;
        orbit.elevation = clamp(orbit.elevation + dy * 0.008, -0.3, 1.55);
      }
      requestRender();
    });
    function endDrag(event) {
      if (drag && canvas.hasPointerCapture(event.pointerId)) { canvas.releasePointerCapture(event.pointerId); }
      drag = null;
    }
    canvas.addEventListener('pointerup', endDrag);
    canvas.addEventListener('pointercancel', endDrag);
    canvas.addEventListener('contextmenu', function (event) { event.preventDefault(); });
    canvas.addEventListener('wheel', function (event) {
      event.preventDefault();
      orbit.distance = clamp(orbit.distance * Math.exp(event.deltaY * 0.001), 0.5, 200);
      requestRender();
    }, { passive: false });
    canvas.addEventListener('dblclick', function () {
      var home = orbit.home;
      orbit.target.copy(home.target);
      orbit.azimuth = home.azimuth;
      orbit.elevation = home.elevation;
      orbit.distance = home.distance;
      requestRender();
    });
    if (typeof ResizeObserver === 'function') {
      new ResizeObserver(function () { resize(); requestRender(); }).observe(canvas);
    } else {
      window.addEventListener('resize', function () { resize(); requestRender(); });
    }

    var projected = new THREE.Vector3();
    api.setFrame = setFrame;
    api.frame = function () { return current; };
    api.play = play;
    api.pause = pause;
    api.playing = function () { return !!clock || videoPlaying(); };
    api.projectJoint = function (j) {
      var q = 3 * (current * frames.joint_count + j);
      placeCamera();
      projected.set(frames.joints[q], frames.joints[q + 1], frames.joints[q + 2]).project(camera);
      return [(projected.x + 1) / 2 * canvas.clientWidth, (1 - projected.y) / 2 * canvas.clientHeight];
    };
    window.epViewer = api;

    playButton.disabled = T < 2;
    slider.disabled = T < 2;
    resize();
    setFrame(video ? videoFrame(video.currentTime || 0) : 0);
  }

  if (document.readyState === 'loading') {
    document.addEventListener('DOMContentLoaded', start);
  } else {
    start();
  }
})();
