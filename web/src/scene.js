// The 3D view: the FCT room's floor and wall or deep space with stars; each spacecraft's bodies as
// boxes (one merged geometry for every body of every spacecraft), thruster plumes (one merged geometry),
// trails (one LineSegments whose fragments after the displayed time are discarded), ISC links (solid
// lines, dashed while dropping), name labels. Camera: OrbitControls, or following one spacecraft.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { colorOf } from './colors.js';
import { frameAt, bodyPosition } from './timeline.js';
import { MergedCopies } from './merged.js';

const Y = new THREE.Vector3(0, 1, 0);
// Trail segments drawn at most (all spacecraft): 3 robots keep ~33 min of trail, 100 spacecraft 60 s
// at 2 frames a second. A software renderer's cost is in the vertices of the trails.
const TRAIL_SEGMENTS = 12000;

function trailMaterial() {
  return new THREE.ShaderMaterial({
    uniforms: { uNow: { value: 0 }, uFade: { value: 120 } },
    vertexShader: `
      attribute float tv; attribute vec3 tcol;
      varying float vT; varying vec3 vC;
      void main() { vT = tv; vC = tcol; gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0); }`,
    fragmentShader: `
      uniform float uNow; uniform float uFade;
      varying float vT; varying vec3 vC;
      void main() {
        if (vT > uNow) discard;
        float a = 0.25 + 0.75 * clamp(1.0 - (uNow - vT) / uFade, 0.0, 1.0);
        gl_FragColor = vec4(vC, a);
      }`,
    transparent: true,
    depthWrite: false,
  });
}

/** The WebGL renderer's name (a software one, SwiftShader or llvmpipe, draws without antialiasing). */
let rendererNameCache = null;
export function rendererName() {
  if (rendererNameCache !== null) return rendererNameCache;
  rendererNameCache = '';
  try {
    const gl = document.createElement('canvas').getContext('webgl2') || document.createElement('canvas').getContext('webgl');
    if (gl) {
      const ext = gl.getExtension('WEBGL_debug_renderer_info');
      rendererNameCache = String(gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
      const lose = gl.getExtension('WEBGL_lose_context');
      if (lose) lose.loseContext();
    }
  } catch {
    /* no WebGL: the renderer's constructor says so */
  }
  return rendererNameCache;
}

function textSprite(text, color, height) {
  const c = document.createElement('canvas');
  const ctx = c.getContext('2d');
  const fs = 40;
  ctx.font = `600 ${fs}px sans-serif`;
  const w = Math.ceil(ctx.measureText(text).width) + 16;
  c.width = w;
  c.height = fs + 16;
  ctx.font = `600 ${fs}px sans-serif`;
  ctx.fillStyle = 'rgba(0,0,0,0.55)';
  ctx.fillRect(0, 0, c.width, c.height);
  ctx.fillStyle = color;
  ctx.textBaseline = 'middle';
  ctx.fillText(text, 8, c.height / 2);
  const tex = new THREE.CanvasTexture(c);
  tex.colorSpace = THREE.SRGBColorSpace;
  const s = new THREE.Sprite(new THREE.SpriteMaterial({ map: tex, depthTest: false, transparent: true }));
  s.scale.set((height * c.width) / c.height, height, 1);
  s.renderOrder = 10;
  return s;
}

export class Scene3D {
  constructor(canvas, doc) {
    this.canvas = canvas;
    this.doc = doc;
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: !/SwiftShader|llvmpipe|Software/i.test(rendererName()), powerPreference: 'high-performance' });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.05, 1e5);
    this.camera.up.set(0, 0, 1);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.enableDamping = false;
    this.dirty = true; // drawn again on the next animation frame (the camera moved, the time changed...)
    this.controls.addEventListener('change', () => { this.dirty = true; });
    this.follow = -1;
    this.showTrails = true;
    this.tmp = new THREE.Vector3();
    this.scPos = []; // displayed position (body 0) per spacecraft
    this.build();
    this.resize();
  }

  get room() {
    return (this.doc.environment && this.doc.environment.kind) === 'room';
  }

  /** Extent of the formation over every frame so far (for the camera, the star field, the sizes). */
  extent() {
    const fr = this.doc.frames;
    let r = 0;
    let size = 0.5;
    for (const sc of this.doc.spacecraft) for (const b of sc.bodies) size = Math.max(size, ...b.box_m);
    for (const sf of fr.spacecraft) {
      const pos = sf.bodies[0] ? sf.bodies[0].position_m : [];
      const step = Math.max(1, Math.floor(pos.length / 50));
      for (let i = 0; i < pos.length; i += step) r = Math.max(r, Math.hypot(pos[i][0], pos[i][1], pos[i][2]));
      if (pos.length) r = Math.max(r, Math.hypot(...pos[pos.length - 1]));
    }
    return { r: Math.max(r, size * 2), size };
  }

  build() {
    const doc = this.doc;
    const env = doc.environment || { kind: 'space' };
    const { r, size } = this.extent();
    this.size = size;
    const wallR = env.wall_radius_m || 6.096;
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x303040, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.8);
    sun.position.set(0.4, -0.6, 1);
    this.scene.add(sun);

    if (this.room) {
      this.scene.background = new THREE.Color(0x20242c);
      const floor = new THREE.Mesh(new THREE.CircleGeometry(wallR, 96), new THREE.MeshBasicMaterial({ color: 0x7d828c }));
      this.scene.add(floor);
      const grid = new THREE.GridHelper(Math.ceil(wallR) * 2, Math.ceil(wallR) * 2, 0x5c6270, 0x70757f);
      grid.rotation.x = Math.PI / 2;
      grid.position.z = 0.002;
      this.scene.add(grid);
      const ring = [];
      for (let k = 0; k <= 128; k++) {
        const a = (k / 128) * Math.PI * 2;
        ring.push(new THREE.Vector3(wallR * Math.cos(a), wallR * Math.sin(a), 0.01));
      }
      this.scene.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(ring), new THREE.LineBasicMaterial({ color: 0xffd54a })));
      const wallGeo = new THREE.CylinderGeometry(wallR, wallR, 0.6, 96, 1, true);
      wallGeo.rotateX(Math.PI / 2);
      wallGeo.translate(0, 0, 0.3);
      const wall = new THREE.Mesh(wallGeo, new THREE.MeshBasicMaterial({ color: 0xc9b458, transparent: true, opacity: 0.18, side: THREE.DoubleSide, depthWrite: false }));
      this.scene.add(wall);
      const d = Math.max(2.5 * r, 0.8 * wallR);
      this.home = { target: new THREE.Vector3(0, 0, 0.3), eye: new THREE.Vector3(0, -d * 1.15, d * 0.95) };
    } else {
      this.scene.background = new THREE.Color(0x02030a);
      const n = 2500;
      const p = new Float32Array(n * 3);
      let seed = 12345;
      const rnd = () => ((seed = (seed * 16807) % 2147483647) / 2147483647);
      for (let k = 0; k < n; k++) {
        const u = rnd() * 2 - 1;
        const a = rnd() * Math.PI * 2;
        const s = Math.sqrt(1 - u * u);
        p.set([s * Math.cos(a), s * Math.sin(a), u], k * 3);
      }
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(p, 3));
      this.stars = new THREE.Points(g, new THREE.PointsMaterial({ color: 0xffffff, size: 1.6, sizeAttenuation: false }));
      this.stars.frustumCulled = false;
      this.starRadius = r * 40;
      this.stars.scale.setScalar(this.starRadius);
      this.scene.add(this.stars);
      const grid = new THREE.PolarGridHelper(r * 1.2, 12, 6, 64, 0x223355, 0x1a2640);
      grid.rotation.x = Math.PI / 2;
      this.scene.add(grid);
      this.camera.far = this.starRadius * 2;
      this.camera.near = Math.max(0.05, r / 2000);
      this.camera.updateProjectionMatrix();
      this.home = { target: new THREE.Vector3(0, 0, 0), eye: new THREE.Vector3(0, -r * 2.2, r * 1.6) };
    }
    this.camera.position.copy(this.home.eye);
    this.controls.target.copy(this.home.target);
    this.controls.update();

    // Bodies: one instance per body of every spacecraft.
    this.bodyIndex = []; // instance -> spacecraft
    let nb = 0;
    for (const sc of doc.spacecraft) nb += sc.bodies.length;
    this.bodies = new MergedCopies(new THREE.BoxGeometry(1, 1, 1), nb, new THREE.MeshLambertMaterial({ color: 0xffffff, vertexColors: true }), { colors: true });
    const col = new THREE.Color();
    doc.spacecraft.forEach((sc, i) => {
      col.set(colorOf(i));
      sc.bodies.forEach((b, bi) => {
        const c = col.clone().multiplyScalar(bi === 0 ? 1 : 0.75 + 0.25 * (bi % 2));
        this.bodies.setColor(this.bodyIndex.length, c);
        this.bodyIndex.push(i);
      });
    });
    this.scene.add(this.bodies.mesh);

    // Thruster plumes: a cone, apex at the thruster, along the exhaust (-direction), length by duty.
    let nt = 0;
    for (const sc of doc.spacecraft) nt += (sc.thrusters || []).length;
    const cone = new THREE.ConeGeometry(0.35, 1, 10, 1, true);
    cone.translate(0, -0.5, 0);
    cone.rotateX(Math.PI); // apex at the origin, opening along +y
    this.plumes = new MergedCopies(cone, nt, new THREE.MeshBasicMaterial({ color: 0xff8a1f, transparent: true, opacity: 0.85, depthWrite: false, side: THREE.DoubleSide }), { normals: false });
    this.plumeLen = this.room ? 0.4 : size * 0.8;
    this.scene.add(this.plumes.mesh);
    // Per-thruster constant rotation (cone +y onto -direction) and position.
    this.thr = doc.spacecraft.map((sc) => (sc.thrusters || []).map((th) => ({
      body: th.body || 0,
      pos: new THREE.Vector3(...th.position_m),
      rot: new THREE.Quaternion().setFromUnitVectors(Y, new THREE.Vector3(...th.direction).normalize().negate()),
    })));

    // Trails.
    this.trail = new THREE.LineSegments(new THREE.BufferGeometry(), trailMaterial());
    this.trail.frustumCulled = false;
    this.trailCap = 0;
    this.trailCount = 0;
    this.trailFrames = 0; // frames already in the trail
    this.scene.add(this.trail);
    this.appendTrails();

    // Links.
    const nl = (doc.links || []).length;
    this.linkIdx = (doc.links || []).map((l) => [doc.spacecraft.findIndex((s) => s.name === l.from), doc.spacecraft.findIndex((s) => s.name === l.to)]);
    const mk = (mat, withDist) => {
      const g = new THREE.BufferGeometry();
      g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(Math.max(1, nl) * 6), 3).setUsage(THREE.DynamicDrawUsage));
      if (withDist) g.setAttribute('lineDistance', new THREE.BufferAttribute(new Float32Array(Math.max(1, nl) * 2), 1).setUsage(THREE.DynamicDrawUsage));
      g.setDrawRange(0, 0);
      const l = new THREE.LineSegments(g, mat);
      l.frustumCulled = false;
      this.scene.add(l);
      return l;
    };
    this.linksOk = mk(new THREE.LineBasicMaterial({ color: 0x7fe0ff, transparent: true, opacity: 0.55 }), false);
    const dash = this.room ? 0.15 : size * 0.6;
    this.linksDrop = mk(new THREE.LineDashedMaterial({ color: 0xff4d4d, dashSize: dash, gapSize: dash }), true);

    // Labels (a few spacecraft only: a hundred sprites would only clutter the view).
    this.labels = [];
    if (doc.spacecraft.length <= 24) {
      doc.spacecraft.forEach((sc, i) => {
        const s = textSprite(sc.name + (sc.leader ? ' (leader)' : ''), colorOf(i), this.room ? 0.28 : size * 0.8);
        this.scene.add(s);
        this.labels.push(s);
      });
    }
    this.m4 = new THREE.Matrix4();
    this.q = new THREE.Quaternion();
    this.q2 = new THREE.Quaternion();
    this.v = new THREE.Vector3();
    this.s = new THREE.Vector3();
    this.hidden = new THREE.Matrix4().makeScale(0, 0, 0);
  }

  /**
   * Adds the trail segments of the frames received since the last call (all of them for a replay),
   * time-major (frame k's segment of every spacecraft, then frame k+1's), so that the trail's window of
   * time is one contiguous draw range.
   */
  appendTrails() {
    const fr = this.doc.frames;
    const ts = fr.t_s;
    const ns = fr.spacecraft.length;
    let n = ts.length;
    for (const sf of fr.spacecraft) n = Math.min(n, sf.bodies[0] ? sf.bodies[0].position_m.length : 0);
    const from = Math.max(1, this.trailFrames);
    if (n <= from || ns === 0) return;
    const add = (n - from) * ns;
    const need = this.trailCount + add;
    const g = this.trail.geometry;
    if (need > this.trailCap) {
      const cap = Math.max(1024, need * 2);
      const pos = new Float32Array(cap * 6);
      const tv = new Float32Array(cap * 2);
      const tc = new Float32Array(cap * 6);
      if (this.trailCap) {
        pos.set(g.getAttribute('position').array.subarray(0, this.trailCount * 6));
        tv.set(g.getAttribute('tv').array.subarray(0, this.trailCount * 2));
        tc.set(g.getAttribute('tcol').array.subarray(0, this.trailCount * 6));
      }
      g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
      g.setAttribute('tv', new THREE.BufferAttribute(tv, 1));
      g.setAttribute('tcol', new THREE.BufferAttribute(tc, 3));
      this.trailCap = cap;
    }
    const pos = g.getAttribute('position');
    const tv = g.getAttribute('tv');
    const tc = g.getAttribute('tcol');
    const cols = fr.spacecraft.map((_, i) => new THREE.Color(colorOf(i)));
    const start = this.trailCount;
    const room = this.room;
    for (let k = from; k < n; k++) {
      for (let i = 0; i < ns; i++) {
        const p = fr.spacecraft[i].bodies[0].position_m;
        const s = this.trailCount++;
        const a = p[k - 1];
        const b = p[k];
        pos.array.set([a[0], a[1], room ? 0.01 : a[2], b[0], b[1], room ? 0.01 : b[2]], s * 6);
        tv.array[s * 2] = ts[k - 1];
        tv.array[s * 2 + 1] = ts[k];
        const c = cols[i];
        tc.array.set([c.r, c.g, c.b, c.r, c.g, c.b], s * 6);
      }
    }
    this.trailFrames = n;
    for (const [attr, w] of [[pos, 6], [tv, 2], [tc, 6]]) {
      attr.clearUpdateRanges();
      attr.addUpdateRange(start * w, (this.trailCount - start) * w);
      attr.needsUpdate = true;
    }
    this.dirty = true;
  }

  /** Draws the trail's last `trailFrames_` frames up to frame lookup f (a budget of segments in all). */
  trailRange(f) {
    const ns = Math.max(1, this.doc.spacecraft.length);
    const g = this.trail.geometry;
    if (f.i < 0 || this.trailCount === 0) {
      g.setDrawRange(0, 0);
      return;
    }
    const window = Math.max(20, Math.floor(TRAIL_SEGMENTS / ns));
    const kEnd = Math.min(this.trailFrames - 1, f.i + 1); // the segment ending at frame kEnd, partly drawn
    const kStart = Math.max(1, kEnd - window + 1);
    const first = (kStart - 1) * ns;
    const count = Math.max(0, Math.min(this.trailCount, kEnd * ns) - first);
    g.setDrawRange(first * 2, count * 2);
    const ts = this.doc.frames.t_s;
    this.trail.material.uniforms.uFade.value = Math.max(1, (ts[kEnd] || 0) - (ts[kStart - 1] || 0));
  }

  resize() {
    const w = this.canvas.clientWidth || 800;
    const h = this.canvas.clientHeight || 600;
    if (this.w === w && this.h === h) return;
    this.w = w;
    this.h = h;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  /** Poses everything at simulated time t. */
  update(t) {
    const doc = this.doc;
    const fr = doc.frames;
    const f = frameAt(fr.t_s, t);
    let bi = 0;
    let ti = 0;
    const m = this.m4;
    const q = this.q;
    const v = this.v;
    const s = this.s;
    const p3 = [0, 0, 0];
    doc.spacecraft.forEach((sc, i) => {
      const sf = fr.spacecraft[i];
      const bq = [];
      const bp = [];
      sc.bodies.forEach((b, k) => {
        const ok = f.i >= 0 && sf && sf.bodies[k] && bodyPosition(sf, k, f, p3);
        if (!ok) {
          this.bodies.set(bi++, this.hidden);
          bq.push(null);
          bp.push(null);
          return;
        }
        const att = sf.bodies[k].attitude;
        const a0 = att[f.i] || [1, 0, 0, 0];
        q.set(a0[1], a0[2], a0[3], a0[0]);
        if (f.a > 0 && att[f.i + 1]) {
          const a1 = att[f.i + 1];
          this.q2.set(a1[1], a1[2], a1[3], a1[0]);
          q.slerp(this.q2, f.a);
        }
        q.normalize();
        v.set(p3[0], p3[1], p3[2]);
        bq.push(q.clone());
        bp.push(v.clone());
        // The box about the body's centre of mass (com_m, in the body's frame) where the document gives it.
        if (b.com_m) v.add(this.tmp.set(b.com_m[0], b.com_m[1], b.com_m[2]).applyQuaternion(q));
        s.set(b.box_m[0], b.box_m[1], b.box_m[2]);
        m.compose(v, q, s);
        this.bodies.set(bi++, m);
      });
      this.scPos[i] = bp[0] ? [bp[0].x, bp[0].y, bp[0].z] : null;
      const thrust = sf && f.i >= 0 ? sf.thrust && sf.thrust[f.i] : null;
      (this.thr[i] || []).forEach((th, k) => {
        const duty = thrust ? thrust[k] || 0 : 0;
        const qb = bq[th.body];
        if (!(duty > 0) || !qb) return; // only the firing thrusters are instances (count below)
        v.copy(th.pos).applyQuaternion(qb).add(bp[th.body]);
        this.q2.copy(qb).multiply(th.rot);
        const len = this.plumeLen * (0.35 + 0.65 * Math.min(1, duty));
        s.set(this.plumeLen * 0.35, len, this.plumeLen * 0.35);
        m.compose(v, this.q2, s);
        this.plumes.set(ti++, m);
      });
      if (this.labels[i]) {
        const top = bp[bp.length - 1] || bp[0];
        if (top) {
          this.labels[i].visible = true;
          this.labels[i].position.set(top.x, top.y, top.z + (this.room ? 0.55 : this.size * 1.2));
        } else this.labels[i].visible = false;
      }
    });
    this.bodies.commit(bi);
    this.plumes.commit(ti);
    this.firing = ti;

    // Links: from the centre of one spacecraft's bodies to the other's.
    const centre = (i) => {
      const sf = fr.spacecraft[i];
      if (!sf || f.i < 0) return null;
      let x = 0, y = 0, z = 0, n = 0;
      for (let k = 0; k < sf.bodies.length; k++) {
        if (bodyPosition(sf, k, f, p3)) { x += p3[0]; y += p3[1]; z += p3[2]; n++; }
      }
      return n ? [x / n, y / n, z / n] : null;
    };
    const centres = doc.spacecraft.map((_, i) => centre(i));
    const drop = f.i >= 0 && fr.links_dropping ? fr.links_dropping[f.i] || [] : [];
    const okPos = this.linksOk.geometry.getAttribute('position');
    const dpPos = this.linksDrop.geometry.getAttribute('position');
    const dpDist = this.linksDrop.geometry.getAttribute('lineDistance');
    let no = 0;
    let nd = 0;
    this.linkIdx.forEach(([a, b], l) => {
      const pa = centres[a];
      const pb = centres[b];
      if (!pa || !pb) return;
      if (drop[l]) {
        dpPos.array.set([...pa, ...pb], nd * 6);
        dpDist.array[nd * 2] = 0;
        dpDist.array[nd * 2 + 1] = Math.hypot(pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]);
        nd++;
      } else {
        okPos.array.set([...pa, ...pb], no * 6);
        no++;
      }
    });
    okPos.needsUpdate = true;
    dpPos.needsUpdate = true;
    dpDist.needsUpdate = true;
    this.linksOk.geometry.setDrawRange(0, no * 2);
    this.linksDrop.geometry.setDrawRange(0, nd * 2);
    this.linksDropping = nd;

    this.trail.visible = this.showTrails;
    this.trail.material.uniforms.uNow.value = t;
    this.trailRange(f);

    // Follow: keep the camera's offset from the followed spacecraft.
    if (this.follow >= 0 && this.scPos[this.follow]) {
      const p = this.scPos[this.follow];
      v.set(p[0], p[1], p[2]).sub(this.controls.target);
      this.camera.position.add(v);
      this.controls.target.add(v);
    }
    this.controls.update();
    if (this.stars) this.stars.position.copy(this.camera.position);
    if (this.t !== t || this.trail.visible !== this.trailShown) this.dirty = true;
    this.trailShown = this.trail.visible;
    this.t = t;
  }

  setFollow(i) {
    this.follow = i;
    if (i < 0) return;
    const p = this.scPos[i];
    if (!p) return;
    const d = this.room ? 4 : this.size * 12;
    this.controls.target.set(p[0], p[1], p[2]);
    this.camera.position.set(p[0] - d * 0.6, p[1] - d, p[2] + d * 0.7);
    this.dirty = true;
  }

  home_() {
    this.follow = -1;
    this.camera.position.copy(this.home.eye);
    this.controls.target.copy(this.home.target);
    this.dirty = true;
  }

  /** The spacecraft nearest the pointer (canvas coordinates) within 24 px, or -1. */
  pick(x, y) {
    let best = -1;
    let bestD = 24;
    const v = new THREE.Vector3();
    this.scPos.forEach((p, i) => {
      if (!p) return;
      v.set(p[0], p[1], p[2]).project(this.camera);
      if (v.z > 1) return;
      const d = Math.hypot((v.x + 1) * 0.5 * this.w - x, (1 - v.y) * 0.5 * this.h - y);
      if (d < bestD) { bestD = d; best = i; }
    });
    return best;
  }

  /** Draws the scene when something changed since the last time (or always with force); true if drawn. */
  render(force = false) {
    this.resize();
    if (!this.dirty && !force) return false;
    this.dirty = false;
    this.renderer.render(this.scene, this.camera);
    return true;
  }
}
