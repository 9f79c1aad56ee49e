// The pipe network from above on a 2D canvas: pipes, openings and junctions labelled, an
// optional highlighted route, and robots (true and estimated positions).
export class NetworkCanvas {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.network = null;
    this.route = [];
    this.robots = {};
  }

  setNetwork(network) {
    this.network = network;
    const pts = [];
    for (const n of network.nodes) pts.push(n.at);
    if (network.kind === 'room') {
      const [sx, sy] = network.room_size_m;
      pts.push([0, 0, 0], [sx, sy, 0]);
    }
    const xs = pts.map(p => p[0]), ys = pts.map(p => p[1]);
    this.bounds = {x0: Math.min(...xs), x1: Math.max(...xs), y0: Math.min(...ys), y1: Math.max(...ys)};
    this.draw();
  }

  setRoute(via) { this.route = via || []; this.draw(); }
  setRobots(robots) { this.robots = robots || {}; this.draw(); }

  toCanvas(p) {
    const {x0, x1, y0, y1} = this.bounds;
    const w = this.canvas.width, h = this.canvas.height, m = 30;
    const s = Math.min((w - 2 * m) / Math.max(1e-6, x1 - x0), (h - 2 * m) / Math.max(1e-6, y1 - y0));
    const ox = (w - s * (x1 - x0)) / 2, oy = (h - s * (y1 - y0)) / 2;
    return [ox + s * (p[0] - x0), h - (oy + s * (p[1] - y0))];
  }

  draw() {
    const {ctx, canvas, network} = this;
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    if (!network) return;
    const byId = Object.fromEntries(network.nodes.map(n => [n.id, n]));
    const line = (a, b, color, width) => {
      const [ax, ay] = this.toCanvas(a), [bx, by] = this.toCanvas(b);
      ctx.strokeStyle = color; ctx.lineWidth = width;
      ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.stroke();
    };
    if (network.kind === 'room') {
      const [sx, sy] = network.room_size_m;
      const c = [[0, 0], [sx, 0], [sx, sy], [0, sy], [0, 0]];
      for (let i = 0; i + 1 < c.length; ++i) line(c[i], c[i + 1], '#8891a5', 3);
      for (const r of network.routes) {
        for (let i = 0; i + 1 < r.waypoints.length; ++i) line(r.waypoints[i], r.waypoints[i + 1], '#e9a23b', 2);
      }
    }
    for (const p of network.pipes) line(byId[p.from].at, byId[p.to].at, '#8891a5', 4);
    for (let i = 0; i + 1 < this.route.length; ++i) {
      if (byId[this.route[i]] && byId[this.route[i + 1]]) line(byId[this.route[i]].at, byId[this.route[i + 1]].at, '#e9a23b', 6);
    }
    ctx.font = '12px system-ui';
    // Labels go where they neither overlap one already drawn nor leave the canvas (the two
    // robots, metres apart, share a pixel on a 4 km network): the first free spot of a few
    // around the point, else the nearest one inside the canvas.
    const placed = [];
    const label = (text, x, y) => {
      const w = ctx.measureText(text).width, h = 12;
      const spots = [[8, 14], [8, -6], [-w - 8, 14], [-w - 8, -6], [8, 28], [-w - 8, 28], [8, -20], [-w - 8, -20]];
      const inside = ([dx, dy]) => {
        const bx = Math.min(Math.max(x + dx, 2), this.canvas.width - w - 2);
        const by = Math.min(Math.max(y + dy, h + 2), this.canvas.height - 2);
        return [bx, by];
      };
      const free = ([bx, by]) => placed.every(([px, py, pw]) => bx + w < px || px + pw < bx || by < py - h || py < by - h);
      let spot = inside(spots[0]);
      for (const s of spots) {
        const c = inside(s);
        if (free(c)) { spot = c; break; }
      }
      placed.push([spot[0], spot[1], w]);
      ctx.fillText(text, spot[0], spot[1]);
    };
    for (const n of network.nodes) {
      if (n.type === 'bend') continue;
      const [x, y] = this.toCanvas(n.at);
      ctx.fillStyle = n.type === 'opening' ? '#7bd88f' : '#c3a6ff';
      ctx.beginPath(); ctx.arc(x, y, 5, 0, 2 * Math.PI); ctx.fill();
      label(`${n.id} (${n.type})`, x, y);
    }
    this.labels = placed;
    const colors = {leader: '#ff6b6b', follower: '#4fc3f7'};
    for (const [name, r] of Object.entries(this.robots)) {
      const color = colors[name] || '#fff';
      if (r.truth) {
        const [x, y] = this.toCanvas(r.truth);
        ctx.strokeStyle = color; ctx.lineWidth = 2;
        ctx.beginPath(); ctx.arc(x, y, 7, 0, 2 * Math.PI); ctx.stroke();
      }
      if (r.estimate) {
        const [x, y] = this.toCanvas(r.estimate);
        ctx.fillStyle = color;
        ctx.beginPath(); ctx.arc(x, y, 4, 0, 2 * Math.PI); ctx.fill();
        label(name, x, y);
      }
    }
  }
}
