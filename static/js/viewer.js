// The 3D view: meshcat's own browser viewer, fed from our websocket.
//
// The meshcat bundle (/vendor/meshcat/main.min.js, from the installed meshcat
// Python package) is loaded with a classic <script> tag and defines the global
// `MeshCat`. We never call `viewer.connect()`: meshcat's own websocket/zmq
// server is not used, every command arrives in our `scene` and `frame` messages.

const TRAIL_POINTS = 1500; // the newest positions kept per trail
const TRAIL_STEP_M = 0.002; // a new point only once the body has moved 2 mm
const TRAIL_REDRAW_EVERY = 4; // new points between two redraws of a trail

export class RobotViewer {
  constructor(element) {
    this.element = element;
    this.viewer = null;
    this.trails = [];
    this.hidden = new Set(); // meshcat paths of the bodies out of play now
    this.reframe();
    if (typeof window.MeshCat === "undefined") {
      element.textContent = "The 3D viewer could not be loaded (/vendor/meshcat/main.min.js).";
      element.classList.add("viewer-missing");
      return;
    }
    this.viewer = new window.MeshCat.Viewer(element);
    // meshcat sizes its canvas to the *window* height by default; make it fill
    // our box instead, on every call it makes (window resize) and ours.
    const sizeToBox = this.viewer.set_3d_pane_size.bind(this.viewer);
    this.viewer.set_3d_pane_size = (w, h) =>
      sizeToBox(w ?? element.clientWidth, h ?? element.clientHeight);
    new ResizeObserver(() => this.viewer.set_3d_pane_size()).observe(element);
    this.viewer.set_3d_pane_size();
  }

  // After a new `hello`, aim the camera at the robot again from the next frame on.
  reframe() {
    this.seen = null; // box of every body origin seen since: {lo: [x,y,z], hi: [x,y,z]}
    this.framed = null; // the box the camera was last aimed at (with a margin)
    this.autoFrame = true;
  }

  // meshcat's default camera sits 3 m along +x looking at the world origin; our
  // robots stand elsewhere (an arm on a pedestal, a mobile base driving away).
  // So the camera follows the box of all body positions seen so far: it looks
  // at its middle from the side (-y), and backs off when a body leaves the box
  // it was aimed at (an arm swinging up, a base driving off). It never zooms in
  // again, and stops for good once the student drags or zooms the view.
  followBodies(poses) {
    let box = this.seen;
    for (const [path, m] of Object.entries(poses)) {
      const p = [m[12], m[13], m[14]]; // translation of a column-major 4x4
      if (!p.every(Number.isFinite)) continue;
      // Bodies out of play (a released load, a force arrow while no force acts) must
      // not pull the camera away.
      if (this.hidden.has(path)) continue;
      // Robots stand on the floor (z = 0): keep it in view.
      box ??= { lo: [p[0], p[1], 0], hi: [p[0], p[1], 0] };
      for (let i = 0; i < 3; i++) {
        box.lo[i] = Math.min(box.lo[i], p[i]);
        box.hi[i] = Math.max(box.hi[i], p[i]);
      }
    }
    this.seen = box;
    if (!box) return;
    const f = this.framed;
    if (f && box.lo.every((v, i) => v >= f.lo[i]) && box.hi.every((v, i) => v <= f.hi[i])) return;
    // Aim at the box grown by a margin, so slow growth does not move the camera every frame.
    const size = Math.max(...box.hi.map((v, i) => v - box.lo[i]), 0.5);
    const margin = 0.15 * size;
    this.framed = { lo: box.lo.map((v) => v - margin), hi: box.hi.map((v) => v + margin) };
    this.aimAt(this.framed);
  }

  // meshcat turns its whole scene so that z is up, and cancels that turn for the
  // camera ("/Cameras/default/rotated"): camera and orbit target therefore live
  // in three.js's y-up world, where a meshcat point (x, y, z) is (x, z, -y).
  aimAt({ lo, hi }) {
    const v = this.viewer;
    if (!v.camera || !v.controls) return; // an unknown meshcat: keep its view
    if (v.controls !== this.watchedControls) {
      this.watchedControls = v.controls;
      v.controls.addEventListener("start", () => {
        this.autoFrame = false;
      });
    }
    const centre = lo.map((x, i) => (x + hi[i]) / 2);
    const radius = Math.hypot(...hi.map((x, i) => (x - lo[i]) / 2));
    const d = 1.3 * radius + 0.3; // the default camera (75° field) sees about 1.5 d top to bottom
    const yUp = ([x, y, z]) => [x, z, -y];
    v.controls.target.set(...yUp(centre));
    v.camera.position.set(...yUp([centre[0] + 0.3 * d, centre[1] - d, centre[2] + 0.2 * d]));
    v.controls.update();
    v.set_dirty();
  }

  // A `scene` message: meshcat commands (set_object, set_transform,
  // set_property, delete), applied in order, and the trails to record. A new
  // scene (a reset) starts every trail afresh.
  applyScene(commands, trails = []) {
    if (!this.viewer) return;
    for (const cmd of commands) this.command(cmd);
    this.trails = trails.map((t) => ({ ...t, points: [], sinceDraw: 0 }));
  }

  command(cmd) {
    try {
      this.viewer.handle_command(cmd);
    } catch (err) {
      console.warn("adaptlab: meshcat command failed", cmd.type, cmd.path, err);
    }
  }

  // Trails: each frame's pose of a trail body adds its position (column-major:
  // the translation is entries 12..14); every few frames the line is redrawn
  // from the server's template with the recorded points.
  recordTrails(poses) {
    for (const trail of this.trails) {
      const m = poses[trail.body];
      if (!m || this.hidden.has(trail.body)) continue;
      const p = [m[12], m[13], m[14]];
      const last = trail.points[trail.points.length - 1];
      if (last && Math.hypot(p[0] - last[0], p[1] - last[1], p[2] - last[2]) < TRAIL_STEP_M) continue;
      trail.points.push(p);
      if (trail.points.length > TRAIL_POINTS) trail.points.shift();
      if (++trail.sinceDraw >= TRAIL_REDRAW_EVERY && trail.points.length >= 2) this.drawTrail(trail);
    }
  }

  drawTrail(trail) {
    trail.sinceDraw = 0;
    const cmd = structuredClone(trail.template);
    cmd.object.geometries[0].data.attributes.position.array = trail.points.flat();
    this.command(cmd);
  }

  // A frame's `visible`: {"/meshcat/path": shown} for the bodies whose visibility changed.
  applyVisibility(visible) {
    if (!this.viewer || !visible) return;
    for (const [path, shown] of Object.entries(visible)) {
      if (shown) this.hidden.delete(path);
      else this.hidden.add(path);
      this.viewer.handle_command({ type: "set_property", path, property: "visible", value: shown });
    }
  }

  // A frame's `poses`: {"/meshcat/path": [16 floats, column-major]}.
  // handle_command splits the path string and marks the scene for redraw;
  // meshcat renders at most once per animation frame.
  applyPoses(poses) {
    if (!this.viewer || !poses) return;
    if (this.autoFrame) this.followBodies(poses);
    this.recordTrails(poses);
    for (const [path, matrix] of Object.entries(poses)) {
      this.viewer.handle_command({ type: "set_transform", path, matrix });
    }
  }
}
