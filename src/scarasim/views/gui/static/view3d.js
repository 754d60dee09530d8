/* The 3-D view (three.js, vendored under /static/vendor/): the robot to scale from the
 * skeleton points the API gives (/api/fk, or one simulation sample), the reachable workspace
 * (its boundary polygons, at the top and bottom of the tool's z range), the tool path traced
 * up to the current sample, and a drilling job's plate and holes.  World frame = the robot's
 * base frame (m, z up).  Drawn on demand only (no render loop).
 */
import * as THREE from "three";
import { OrbitControls } from "/static/vendor/OrbitControls.js";

const UP = new THREE.Vector3(0, 1, 0);

class View3D {
  constructor(container, robot, workspace) {
    this.container = container;
    this.robot = robot;
    const R = robot.drawing.reach;
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xfbfcfe);
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.01 * R, 40 * R);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(1.0 * R, -1.6 * R, 1.1 * R);
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    container.appendChild(this.renderer.domElement);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(0.3 * R, 0, 0.5 * (robot.drawing.floor_z + robot.geometry.d1));
    this.controls.update();
    this.controls.addEventListener("change", () => this.render());
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8890a0, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(R, -R, 3 * R);
    this.scene.add(sun);
    this._floor(R);
    this._workspace(workspace);
    this._robotParts(R);
    this.path = this._line(0xd62728);
    this.jobGroup = new THREE.Group();
    this.scene.add(this.jobGroup);
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  _floor(R) {
    const grid = new THREE.GridHelper(2.4 * R, 24, 0xc3c9d3, 0xe1e5eb);
    grid.rotation.x = Math.PI / 2; // GridHelper lies in x-z; the floor is x-y
    grid.position.z = this.robot.drawing.floor_z;
    this.scene.add(grid);
    this.scene.add(new THREE.AxesHelper(0.25 * R).translateZ(this.robot.drawing.floor_z));
  }

  /* The reachable region as translucent fills at the bottom and the top of the tool's z range. */
  _workspace(ws) {
    for (const [z, opacity] of [[ws.z_min, 0.35], [ws.z_max, 0.12]]) {
      const mat = new THREE.MeshBasicMaterial({ color: 0x6baed6, transparent: true, opacity,
        side: THREE.DoubleSide, depthWrite: false });
      for (const poly of ws.boundary) {
        const shape = new THREE.Shape(poly.map(([x, y]) => new THREE.Vector2(x, y)));
        const fill = new THREE.Mesh(new THREE.ShapeGeometry(shape, 4), mat);
        fill.position.z = z;
        this.scene.add(fill);
      }
    }
  }

  _robotParts(R) {
    const mat = (c) => new THREE.MeshStandardMaterial({ color: c, roughness: 0.6, metalness: 0.1 });
    const rod = (radius, color) => {
      const m = new THREE.Mesh(new THREE.CylinderGeometry(radius, radius, 1, 24), mat(color));
      this.scene.add(m);
      return m;
    };
    const d = this.robot.drawing;
    this.parts = {
      base: rod(d.base_radius, 0x9a9a9a), main: rod(0.022 * R, 0x1f4e9a), fore: rod(0.016 * R, 0x2b8a3e),
      quill: rod(0.008 * R, 0x555555), tool: rod(0.004 * R, 0x111111),
    };
    this.joints = [0, 1, 2].map(() => {
      const m = new THREE.Mesh(new THREE.SphereGeometry(0.026 * R, 20, 12), mat(0xeeeeee));
      this.scene.add(m);
      return m;
    });
    this.toolMarker = new THREE.Mesh(new THREE.SphereGeometry(0.012 * R, 20, 12), mat(0xff00ff));
    this.scene.add(this.toolMarker);
  }

  _line(color) {
    // drawn over the translucent workspace fills (the path often lies in their plane)
    const line = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color, depthTest: false }));
    line.frustumCulled = false;
    line.renderOrder = 10;
    this.scene.add(line);
    return line;
  }

  /* A cylinder from point a to point b. */
  static place(mesh, a, b) {
    const va = new THREE.Vector3(...a), vb = new THREE.Vector3(...b);
    const dir = vb.clone().sub(va);
    const len = Math.max(dir.length(), 1e-9);
    mesh.position.copy(va.add(vb).multiplyScalar(0.5));
    mesh.quaternion.setFromUnitVectors(UP, dir.divideScalar(len));
    mesh.scale.set(1, len, 1);
  }

  /* The robot at one configuration: the points of /api/fk's skeleton. */
  setPose(sk) {
    const P = View3D.place, p = this.parts, d1 = sk.shoulder[2];
    P(p.base, [0, 0, this.robot.drawing.floor_z], [0, 0, d1]);
    P(p.main, sk.shoulder, sk.elbow);
    P(p.fore, sk.elbow, sk.wrist);
    P(p.quill, sk.quill_top, sk.flange);
    P(p.tool, sk.flange, sk.tool);
    [sk.shoulder, sk.elbow, sk.wrist].forEach((q, k) => this.joints[k].position.set(...q));
    this.toolMarker.position.set(...sk.tool);
    this.render();
  }

  /* The tool path of a run (x, y, z in m), drawn up to sample `upTo`. */
  setPath(x, y, z) {
    const pos = new Float32Array(3 * x.length);
    for (let i = 0; i < x.length; i++) { pos[3 * i] = x[i]; pos[3 * i + 1] = y[i]; pos[3 * i + 2] = z[i]; }
    this.path.geometry.dispose();
    this.path.geometry = new THREE.BufferGeometry();
    this.path.geometry.setAttribute("position", new THREE.BufferAttribute(pos, 3));
    this.path.geometry.setDrawRange(0, 0);
  }

  traceTo(k) { this.path.geometry.setDrawRange(0, k + 1); }

  /* A drilling job: the plate (around its holes) at the surface height, and each hole. */
  setJob(holes, surfaceZ) {
    this.jobGroup.clear();
    if (!holes || !holes.length) { this.render(); return; }
    const xs = holes.map((h) => h.x), ys = holes.map((h) => h.y), m = 0.03;
    const x0 = Math.min(...xs) - m, x1 = Math.max(...xs) + m, y0 = Math.min(...ys) - m, y1 = Math.max(...ys) + m;
    const t = 0.01;
    const plate = new THREE.Mesh(new THREE.BoxGeometry(x1 - x0, y1 - y0, t),
      new THREE.MeshStandardMaterial({ color: 0xc8a165, transparent: true, opacity: 0.85 }));
    plate.position.set(0.5 * (x0 + x1), 0.5 * (y0 + y1), surfaceZ - t / 2);
    this.jobGroup.add(plate);
    for (const h of holes) {
      const hole = new THREE.Mesh(new THREE.CircleGeometry(0.004, 20), new THREE.MeshBasicMaterial({ color: 0x222222 }));
      hole.position.set(h.x, h.y, surfaceZ + 1e-4);
      this.jobGroup.add(hole);
    }
    this.render();
  }

  toolPoint() { return this.toolMarker.position.toArray(); }

  resize() {
    const w = this.container.clientWidth || 300, h = Math.max(220, Math.round(0.62 * w));
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() { this.renderer.render(this.scene, this.camera); }
}

window.View3D = View3D;
window.dispatchEvent(new Event("scarasim-3d-loaded"));
