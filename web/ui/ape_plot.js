// The review's interactive error plot: each method's position error against chainage on a log
// scale (decades labelled), the review's chainage as a marker, hover for a point's time,
// chainage and error, a click to move the review to that chainage.
import {niceStep} from './api.js';

const COLOURS = {'cooperative Leader': '#ff5252', 'baseline (IMU + odometry)': '#ffab40'};
const PAD = {left: 58, right: 12, top: 10, bottom: 30};

export class ApePlot {
  constructor(canvas, tooltip, onPick) {
    this.canvas = canvas;
    this.tooltip = tooltip;
    this.onPick = onPick;
    this.series = [];
    this.length = 1;
    this.chainage = null;
    this.points = [];  // [x, y, series, index] in CSS pixels, for hovering
    canvas.addEventListener('mousemove', (e) => this.hover(e));
    canvas.addEventListener('mouseleave', () => { this.tooltip.hidden = true; });
    canvas.addEventListener('click', (e) => {
      const near = this.nearest(e);
      const s = near ? near.series.chainage_m[near.index] : this.chainageAt(e.offsetX);
      if (s !== null && this.onPick) this.onPick(s);
    });
    new ResizeObserver(() => this.draw()).observe(canvas);
  }

  setSeries(series, length) {
    this.series = series;
    this.length = Math.max(1, length || Math.max(1, ...series.flatMap(s => s.chainage_m)));
    let lo = Infinity, hi = -Infinity;
    for (const s of series) {
      for (const e of s.error_m) {
        if (e > 0) { lo = Math.min(lo, e); hi = Math.max(hi, e); }
      }
    }
    if (!isFinite(lo)) { lo = 0.001; hi = 1; }
    this.decades = [Math.floor(Math.log10(Math.max(lo, 1e-4))), Math.ceil(Math.log10(Math.max(hi, 1e-3)))];
    if (this.decades[1] <= this.decades[0]) this.decades[1] = this.decades[0] + 1;
    this.draw();
  }

  setChainage(s) {
    this.chainage = s;
    this.draw();
  }

  x(s, w) { return PAD.left + (w - PAD.left - PAD.right) * s / this.length; }
  y(e, h) {
    const [a, b] = this.decades;
    const v = (Math.log10(Math.max(e, Math.pow(10, a))) - a) / (b - a);
    return h - PAD.bottom - (h - PAD.top - PAD.bottom) * v;
  }
  chainageAt(px) {
    const w = this.canvas.clientWidth;
    const s = (px - PAD.left) / (w - PAD.left - PAD.right) * this.length;
    return s >= 0 && s <= this.length ? s : null;
  }

  draw() {
    const c = this.canvas, dpr = window.devicePixelRatio || 1;
    const w = c.clientWidth, h = c.clientHeight;
    if (!w || !h) return;
    c.width = Math.round(w * dpr);
    c.height = Math.round(h * dpr);
    const g = c.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    g.font = '11px system-ui, sans-serif';
    g.strokeStyle = '#3a4154';
    g.fillStyle = '#aab';
    // Decades and chainage ticks.
    const [a, b] = this.decades || [-3, 0];
    g.textAlign = 'right';
    for (let d = a; d <= b; ++d) {
      const y = this.y(Math.pow(10, d), h);
      g.beginPath(); g.moveTo(PAD.left, y); g.lineTo(w - PAD.right, y); g.stroke();
      g.fillText(d >= 0 ? `${Math.pow(10, d)} m` : `${Math.pow(10, d).toFixed(-d)} m`, PAD.left - 6, y + 4);
    }
    const rough = this.length / Math.max(2, Math.floor((w - PAD.left) / 90));
    const step = niceStep(rough);
    g.textAlign = 'center';
    for (let s = 0; s <= this.length + 1e-9; s += step) {
      const x = this.x(s, w);
      g.beginPath(); g.moveTo(x, h - PAD.bottom); g.lineTo(x, h - PAD.bottom + 4); g.stroke();
      g.fillText(step >= 500 ? `${+(s / 1000).toFixed(1)} km` : `${+s.toFixed(1)} m`, x, h - PAD.bottom + 16);
    }
    g.fillText('chainage', w - 40, h - 2);
    // The series, each point the largest error of its stretch.
    this.points = [];
    for (const s of this.series) {
      g.strokeStyle = COLOURS[s.name] || '#90a4ae';
      g.lineWidth = 1.5;
      g.beginPath();
      s.chainage_m.forEach((ch, i) => {
        const x = this.x(ch, w), y = this.y(s.error_m[i], h);
        this.points.push([x, y, s, i]);
        if (i === 0) g.moveTo(x, y); else g.lineTo(x, y);
      });
      g.stroke();
    }
    g.lineWidth = 1;
    // The review's chainage.
    if (this.chainage !== null) {
      const x = this.x(this.chainage, w);
      g.strokeStyle = '#e040fb';
      g.setLineDash([4, 3]);
      g.beginPath(); g.moveTo(x, PAD.top); g.lineTo(x, h - PAD.bottom); g.stroke();
      g.setLineDash([]);
    }
    // Legend.
    g.textAlign = 'left';
    this.series.forEach((s, k) => {
      g.fillStyle = COLOURS[s.name] || '#90a4ae';
      g.fillRect(PAD.left + 8, PAD.top + 6 + 14 * k, 14, 3);
      g.fillStyle = '#ccd';
      g.fillText(s.name, PAD.left + 28, PAD.top + 10 + 14 * k);
    });
  }

  nearest(e) {
    let best = null, bestD = 12 * 12;
    for (const [x, y, series, index] of this.points) {
      const d = (x - e.offsetX) ** 2 + (y - e.offsetY) ** 2;
      if (d < bestD) { bestD = d; best = {series, index}; }
    }
    return best;
  }

  hover(e) {
    const near = this.nearest(e);
    if (!near) { this.tooltip.hidden = true; return; }
    const {series: s, index: i} = near;
    this.tooltip.textContent = `${s.name}: ${s.error_m[i].toFixed(3)} m at ${s.chainage_m[i].toFixed(1)} m chainage, t ${s.t_s[i].toFixed(1)} s`;
    this.tooltip.style.left = `${e.offsetX + 12}px`;
    this.tooltip.style.top = `${e.offsetY + 12}px`;
    this.tooltip.hidden = false;
  }
}
