// The 3D view: meshcat's own browser viewer, fed from our websocket.
//
// The meshcat bundle (/vendor/meshcat/main.min.js, from the installed meshcat
// Python package) is loaded with a classic <script> tag and defines the global
// `MeshCat`. We never call `viewer.connect()`: meshcat's own websocket/zmq
// server is not used, every command arrives in our `scene` and `frame` messages.

export class RobotViewer {
  constructor(element) {
    this.element = element;
    this.viewer = null;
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

  // A `scene` message: meshcat commands (set_object, set_transform,
  // set_property, delete), applied in order.
  applyScene(commands) {
    if (!this.viewer) return;
    for (const cmd of commands) {
      try {
        this.viewer.handle_command(cmd);
      } catch (err) {
        console.warn("adaptlab: meshcat command failed", cmd.type, cmd.path, err);
      }
    }
  }

  // A frame's `poses`: {"/meshcat/path": [16 floats, column-major]}.
  // handle_command splits the path string and marks the scene for redraw;
  // meshcat renders at most once per animation frame.
  applyPoses(poses) {
    if (!this.viewer || !poses) return;
    for (const [path, matrix] of Object.entries(poses)) {
      this.viewer.handle_command({ type: "set_transform", path, matrix });
    }
  }
}
