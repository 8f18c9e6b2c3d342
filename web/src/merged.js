// Many copies of one small mesh drawn as ONE merged geometry whose vertices are transformed on the CPU
// each frame. A software WebGL renderer (SwiftShader, headless Chromium) pays per instance of an
// instanced draw; a single plain draw of a few thousand vertices costs it far less.
import * as THREE from 'three';

export class MergedCopies {
  /** template: an indexed BufferGeometry with position (and normal when `normals`). */
  constructor(template, max, material, { normals = true, colors = false } = {}) {
    this.tp = template.getAttribute('position').array;
    this.tn = normals ? template.getAttribute('normal').array : null;
    this.nv = this.tp.length / 3;
    const ti = template.index.array;
    this.ni = ti.length;
    this.max = Math.max(1, max);
    const g = new THREE.BufferGeometry();
    const idx = new (this.nv * this.max > 65535 ? Uint32Array : Uint16Array)(this.ni * this.max);
    for (let k = 0; k < this.max; k++) for (let j = 0; j < this.ni; j++) idx[k * this.ni + j] = ti[j] + k * this.nv;
    g.setIndex(new THREE.BufferAttribute(idx, 1));
    this.pos = new THREE.BufferAttribute(new Float32Array(this.nv * this.max * 3), 3).setUsage(THREE.DynamicDrawUsage);
    g.setAttribute('position', this.pos);
    if (normals) {
      this.nor = new THREE.BufferAttribute(new Float32Array(this.nv * this.max * 3), 3).setUsage(THREE.DynamicDrawUsage);
      g.setAttribute('normal', this.nor);
    }
    if (colors) {
      this.col = new THREE.BufferAttribute(new Float32Array(this.nv * this.max * 3), 3);
      g.setAttribute('color', this.col);
    }
    g.setDrawRange(0, 0);
    this.mesh = new THREE.Mesh(g, material);
    this.mesh.frustumCulled = false;
    this.count = 0;
  }

  setColor(k, c) {
    const a = this.col.array;
    for (let v = 0; v < this.nv; v++) a.set([c.r, c.g, c.b], (k * this.nv + v) * 3);
    this.col.needsUpdate = true;
  }

  /** Copy k at matrix m (a THREE.Matrix4; rotation part used for the normals, which stay unit for boxes). */
  set(k, m) {
    const e = m.elements;
    const p = this.pos.array;
    const tp = this.tp;
    let o = k * this.nv * 3;
    for (let v = 0; v < this.nv * 3; v += 3, o += 3) {
      const x = tp[v], y = tp[v + 1], z = tp[v + 2];
      p[o] = e[0] * x + e[4] * y + e[8] * z + e[12];
      p[o + 1] = e[1] * x + e[5] * y + e[9] * z + e[13];
      p[o + 2] = e[2] * x + e[6] * y + e[10] * z + e[14];
    }
    if (this.tn) {
      const n = this.nor.array;
      const tn = this.tn;
      // Columns of the rotation: the matrix's columns over their lengths (the scales).
      const sx = Math.hypot(e[0], e[1], e[2]) || 1;
      const sy = Math.hypot(e[4], e[5], e[6]) || 1;
      const sz = Math.hypot(e[8], e[9], e[10]) || 1;
      o = k * this.nv * 3;
      for (let v = 0; v < this.nv * 3; v += 3, o += 3) {
        const x = tn[v] / sx, y = tn[v + 1] / sy, z = tn[v + 2] / sz;
        n[o] = e[0] * x + e[4] * y + e[8] * z;
        n[o + 1] = e[1] * x + e[5] * y + e[9] * z;
        n[o + 2] = e[2] * x + e[6] * y + e[10] * z;
      }
    }
  }

  /** Draws copies [0, count) (their vertices uploaded). */
  commit(count) {
    this.count = count;
    const n = count * this.nv * 3;
    for (const a of [this.pos, this.nor]) {
      if (!a) continue;
      a.clearUpdateRanges();
      a.addUpdateRange(0, n);
      a.needsUpdate = true;
    }
    this.mesh.geometry.setDrawRange(0, count * this.ni);
    this.mesh.visible = count > 0;
  }
}
