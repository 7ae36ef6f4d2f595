// The station page: one panel per camera, fed by one websocket (JSON states, binary
// previews), acting through POSTs that carry the page's CSRF header (and the token).
// Plain DOM and canvas, no library: the page must work with no internet.

const csrf = document.querySelector('meta[name="dotcal-csrf"]').content;
const token = new URLSearchParams(location.search).get("token");
const query = token ? `?token=${encodeURIComponent(token)}` : "";
const GOOD_PX = 0.1;
const FAIR_PX = 0.3;
// The server's constants (dotcal/ui/page.py), from the websocket's hello: the panels'
// statuses, the actions, the fewest views a calibration takes, the preview sizes to pick.
let STATUS = {};
let ACTION = {};
let MIN_VIEWS = Infinity;
let PRESETS = [];

// What the page drew, for whoever asks with ?test-hooks in the page's address (the browser
// tests, the latency bench); the page keeps none of it otherwise. Per camera, the last
// preview drawn: its frame, its grey pixels, the dot centres drawn (canvas pixels), the
// preview settings it came under; and when each preview was painted beside the host's
// times for its frame.
const PAINTS_KEPT = 1000;
const hooks = new URLSearchParams(location.search).has("test-hooks") ? { drawn: {}, paints: [] } : null;
if (hooks) window.dotcalStation = { ...hooks, state: (camera) => panels.get(camera)?.state };

const panels = new Map();
let socket = null;

async function post(path, body) {
  const headers = { "Content-Type": "application/json", "X-Dotcal-CSRF": csrf };
  if (token) headers["X-Dotcal-Token"] = token;
  const answer = await fetch(path, { method: "POST", headers, body: JSON.stringify(body ?? {}) });
  const data = await answer.json().catch(() => ({}));
  if (!answer.ok) throw new Error(data.error ?? `${answer.status} ${answer.statusText}`);
  return data;
}

async function get(path) {
  const headers = token ? { "X-Dotcal-Token": token } : {};
  const answer = await fetch(path, { headers });
  const data = await answer.json().catch(() => ({}));
  if (!answer.ok) throw new Error(data.error ?? `${answer.status} ${answer.statusText}`);
  return data;
}

function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") node.className = v;
    else if (k === "text") node.textContent = v;
    else if (k.startsWith("on")) node.addEventListener(k.slice(2), v);
    else node.setAttribute(k, v);
  }
  for (const c of children) node.append(c);
  return node;
}

function fmt(x, digits = 4) {
  return typeof x === "number" && Number.isFinite(x) ? x.toFixed(digits) : "–";
}

class Panel {
  constructor(index) {
    this.index = index;
    this.state = {};
    const id = `cam${index}`;
    this.title = el("span", { id: `${id}-title`, text: `Camera ${index + 1}` });
    this.badge = el("span", { class: "status", role: "status", "aria-live": "polite" });
    this.canvas = el("canvas", { class: "preview", width: 320, height: 240, role: "img",
      "aria-label": `camera ${index + 1}: live preview` });
    this.banner = el("div", { class: "banner" });
    this.view = el("div", { class: "view off" }, this.canvas, this.banner);
    this.hint = el("p", { class: "hint", "aria-live": "polite" });
    this.message = el("p", { class: "message", role: "alert" });
    this.meters = {};
    const bars = el("div", { class: "bars" });
    for (const name of ["x", "y", "size", "skew"]) {
      const meter = el("meter", { min: 0, max: 1, low: 0.7, optimum: 1, value: 0, id: `${id}-${name}` });
      const value = el("span", { text: "0 %" });
      this.meters[name] = [meter, value];
      bars.append(el("label", { for: `${id}-${name}`, text: name }), meter, value);
    }
    this.imageCorners = el("p", { class: "image-corners" });
    const button = (action, text) =>
      el("button", { type: "button", "data-action": action, onclick: () => this.act(action) }, text);
    this.buttons = {
      calibrate: button(ACTION.CALIBRATE, "Calibrate"),
      clear: button(ACTION.CLEAR, "Clear views"),
      verify: button(ACTION.VERIFY, "Verify stored"),
    };
    this.previewChoice = el("select", { id: `${id}-preview`, onchange: () => {
      const p = PRESETS[Number(this.previewChoice.value)];
      this.act(ACTION.PREVIEW, { width: p.width, rate_mfps: p.rate_mfps });
    } }, ...PRESETS.map((p, i) => el("option", { value: String(i), text: p.label })));
    this.previewLabel = el("label", { for: `${id}-preview`, text: "preview " });
    this.viewsTitle = el("h3", { text: "Views" });
    this.thumbs = el("ol", { class: "thumbs", "aria-label": `camera ${index + 1}: views captured` });
    this.results = el("section", { class: "results", hidden: "", "aria-label": `camera ${index + 1}: results` });
    this.verifyBox = el("p", { class: "verify", "aria-live": "polite" });
    this.root = el(
      "section",
      { class: "panel", id, "aria-labelledby": `${id}-title` },
      el("h2", {}, this.title, this.badge),
      this.message,
      this.view,
      this.hint,
      bars,
      this.imageCorners,
      el("div", { class: "toolbar" }, ...Object.values(this.buttons), this.previewLabel, this.previewChoice),
      this.verifyBox,
      this.viewsTitle,
      this.thumbs,
      this.results,
    );
    this.thumbKey = "";
  }

  async act(action, body) {
    try {
      this.message.textContent = "";
      await post(`/api/cameras/${this.index}/${action}${query}`, body);
    } catch (err) {
      this.message.textContent = `${action}: ${err.message}`;
    }
  }

  update(state) {
    this.state = state;
    const serial = state.serial ? ` · ${state.serial}` : "";
    this.title.textContent = `Camera ${this.index + 1}: ${state.port}${serial}`;
    this.badge.textContent = state.status;
    this.badge.className = `status ${String(state.status).replace(/\s+/g, "-")}`;
    this.message.textContent = state.message ?? "";
    const live = Boolean(state.live);
    this.view.classList.toggle("off", !live);
    this.banner.textContent = live ? "" : state.status;
    const g = state.guidance;
    if (g) {
      this.hint.textContent = `next: ${g.hint}`;
      for (const [name, [meter, value]] of Object.entries(this.meters)) {
        meter.value = g.coverage[name];
        value.textContent = `${Math.round(100 * g.coverage[name])} %`;
      }
      const c = g.image_corners;
      this.imageCorners.textContent = `dots in the image corners: ${Object.entries(c)
        .map(([k, n]) => `${k} ${n}`)
        .join(", ")} · frame: ${g.sharpness}`;
    }
    const views = state.views ?? [];
    this.viewsTitle.textContent = `Views: ${views.length} of ${state.target_views ?? "?"}`;
    this.renderThumbs(views);
    const busy = Boolean(state.busy);
    this.buttons.calibrate.disabled = !live || busy || views.length < MIN_VIEWS;
    this.buttons.clear.disabled = !live || busy || views.length === 0;
    this.buttons.verify.disabled = !live || busy;
    this.previewChoice.disabled = !live || busy;
    const size = PRESETS.findIndex((p) => p.width === state.preview?.max_width &&
      p.rate_mfps === state.preview?.max_rate_mfps);
    if (size >= 0 && document.activeElement !== this.previewChoice) this.previewChoice.value = String(size);
    this.renderVerify(state.verify);
    this.renderResults(state);
  }

  renderThumbs(views) {
    const key = views.map((v) => `${v.id}:${v.thumb}`).join(",");
    if (key === this.thumbKey) return;
    this.thumbKey = key;
    const buttons = [...this.thumbs.querySelectorAll("button")];
    const focused = buttons.indexOf(document.activeElement);
    this.thumbs.replaceChildren(
      ...views.map((v, i) => {
        const picture = v.thumb
          ? el("img", { src: `/api/cameras/${this.index}/views/${v.id}.png${query}`,
            alt: `view ${i + 1}, frame ${v.frame_id}` })
          : el("div", { class: "nothumb", role: "img", "aria-label": `view ${i + 1}` });
        const remove = el("button", { type: "button", "data-view": v.id,
          "aria-label": `delete view ${i + 1} (frame ${v.frame_id})`,
          onclick: () => this.act(ACTION.DELETE_VIEW, { view: v.id }) }, "delete");
        const part = v.partial ? " (part of the board)" : "";
        return el("li", {}, picture, el("span", { text: `${i + 1}: ${v.dots} dots${part}` }), remove);
      }),
    );
    // the focus stays in this strip, on the view that took the deleted one's place
    const now = this.thumbs.querySelectorAll("button");
    if (focused >= 0 && now.length) now[Math.min(focused, now.length - 1)].focus();
  }

  renderVerify(v) {
    if (this.state.status === STATUS.VERIFYING) {
      this.verifyBox.replaceChildren(el("span", { class: "spinner" }), " verifying the stored calibration…");
    } else if (v) {
      const verdict = v.passed ? "PASS" : `FAIL (${v.failures.join("; ")})`;
      this.verifyBox.textContent = `verify of stored sequence ${v.sequence}: ${verdict}, ` +
        `${fmt(v.rms_px)} px RMS, ${fmt(v.mean_mm)} mm mean error`;
    } else {
      this.verifyBox.textContent = "";
    }
  }

  renderResults(state) {
    const r = state.result;
    if (state.status === STATUS.SOLVING) {
      this.results.hidden = false;
      this.results.replaceChildren(el("h3", {}, el("span", { class: "spinner" }), " Solving…"),
        el("p", { text: state.message ?? "" }));
      this.resultKey = "";
      return;
    }
    if (!r) {
      this.results.hidden = true;
      this.results.replaceChildren();
      this.resultKey = "";
      return;
    }
    const key = JSON.stringify([r, state.flash, state.status, state.live]);
    if (key === this.resultKey) return;
    this.resultKey = key;
    const hadFocus = this.results.contains(document.activeElement) ? document.activeElement.dataset.action ?? "" : null;
    this.results.hidden = false;
    const std = r.std ?? {};
    const row = (name, value) => el("tr", {}, el("th", { scope: "row", text: name }), el("td", { text: value }));
    const cam = r.camera;
    const pm = (k) => `${fmt(cam[k], 3)} ± ${fmt(std[k], 3)} px`;
    const verdict = r.passed
      ? el("span", { class: "verdict pass", text: "PASS" })
      : el("span", { class: "verdict fail", text: `FAIL: ${(r.failures ?? []).join("; ")}` });
    const table = el("table", { class: "summary" },
      row("views", r.partial_views ? `${r.views} (${r.partial_views} partial)` : String(r.views)),
      row("RMS residual", `${fmt(r.rms_px)} px`),
      row("fx", pm("fx")), row("fy", pm("fy")), row("cx", pm("cx")), row("cy", pm("cy")),
      row("distortion", cam.dist.map((d) => fmt(d, 5)).join(", ")),
      row("thresholds", r.thresholds || "(none)"),
      row("solved in", `${r.seconds} s`),
    );
    const base = `/reports/${encodeURIComponent(r.report)}`;
    const wanted = ["uncertainty.png", "residuals_corrected.png", "view_rms.png", "coverage.png", "distortion.png"];
    const figures = el("div", { class: "figures" },
      ...wanted.filter((f) => r.figures.includes(f)).map((f) =>
        el("a", { href: `${base}/${f}${query}`, target: "_blank" },
          el("img", { src: `${base}/${f}${query}`, alt: f.replace(".png", "").replace("_", " ") }))));
    const accept = el("button", { type: "button", "data-action": ACTION.ACCEPT, onclick: () => this.act(ACTION.ACCEPT) },
      r.accepted ? "Accepted" : "Accept");
    accept.disabled = r.accepted || !r.passed;
    const flash = el("button", { type: "button", class: "danger", "data-action": ACTION.FLASH,
      onclick: () => this.confirmFlash() }, "Flash…");
    flash.disabled = !r.accepted || !state.live || state.status === STATUS.FLASHING;
    const firstShown = this.results.hidden || !this.results.querySelector(".verdict");
    this.results.replaceChildren(
      el("h3", { id: `cam${this.index}-results`, tabindex: "-1" }, `Results: `, verdict),
      el("p", { class: "legend",
        text: "Live dots are now coloured by their residual under this calibration: green below " +
          `${GOOD_PX} px, yellow below ${FAIR_PX} px, red above.` }),
      table,
      figures,
      el("p", {}, el("a", { href: `${base}/report.html${query}`, target: "_blank" }, "the full report")),
      el("div", { class: "toolbar" }, accept, flash),
      this.flashState(state),
    );
    if (hadFocus !== null) {
      // a re-render must not drop the keyboard's place: back to the same control, else the heading
      const again = hadFocus && this.results.querySelector(`[data-action="${hadFocus}"]`);
      (again && !again.disabled ? again : this.results.querySelector("h3")).focus();
    } else if (firstShown && !this.root.contains(document.activeElement)) {
      this.results.scrollIntoView({ block: "nearest" });
    }
  }

  flashState(state) {
    const f = state.flash;
    if (state.status === STATUS.FLASHING) return el("p", { class: "flash-state" }, el("span", { class: "spinner" }), " writing and reading back…");
    if (!f) return el("p", { class: "flash-state", hidden: "" });
    if (f.written && f.verified) {
      const row = f.station_log ? `, station log row ${f.station_log.record}` : "";
      return el("p", { class: "flash-state ok", role: "status" },
        `Flashed: read back identical from camera ${f.serial}: sequence ${f.sequence}, CRC ${f.crc}${row}`);
    }
    const what = f.unknown ? "Flash not proven (the camera may hold it or not)" : "Flash did not take";
    return el("p", { class: "flash-state failed", role: "alert" }, `${what}: ${f.error ?? "not written"}`);
  }

  confirmFlash() {
    const s = this.state;
    confirmDialog(`Write this calibration into camera ${s.serial} on ${s.port}?`, () => this.act(ACTION.FLASH));
  }

  draw(header, pixels) {
    const { width: w, height: h } = header;
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    const ctx = this.canvas.getContext("2d");
    const image = ctx.createImageData(w, h);
    for (let i = 0, j = 0; i < pixels.length; i += 1, j += 4) {
      image.data[j] = image.data[j + 1] = image.data[j + 2] = pixels[i];
      image.data[j + 3] = 255;
    }
    ctx.putImageData(image, 0, 0);
    const guidance = this.drawGuidance(ctx, header);
    if (header.outline.length === 4) {
      ctx.strokeStyle = "#00d0ff";
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      header.outline.forEach(([x, y], i) => (i ? ctx.lineTo(x + 0.5, y + 0.5) : ctx.moveTo(x + 0.5, y + 0.5)));
      ctx.closePath();
      ctx.stroke();
    }
    const centres = header.dots.map(([x, y]) => [x + 0.5, y + 0.5]);
    centres.forEach(([x, y], i) => {
      const r = header.residuals?.[i];
      ctx.strokeStyle = r === undefined || r === null ? "#39ff14" : r < GOOD_PX ? "#39ff14" : r < FAIR_PX ? "#ffd000" : "#ff2020";
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      ctx.arc(x, y, Math.max(2, 6 / header.scale + 1.5), 0, 2 * Math.PI);
      ctx.stroke();
    });
    if (hooks) this.record(header, pixels, centres, guidance);
  }

  record(header, pixels, centres, guidance) {
    const painted = performance.timeOrigin + performance.now();
    const { width: w, height: h } = header;
    // per kind of place ("here": an image corner, "next": a region), the last preview it was
    // drawn on, with the guidance it was drawn from
    this.lastTargeted ??= {};
    for (const t of guidance.targets) {
      this.lastTargeted[t.label] = { frame_id: header.frame_id, width: w, height: h, target: t,
        tinted: guidance.tinted, guidance: this.state.guidance, sensor: [this.state.width, this.state.height] };
    }
    hooks.drawn[this.index] = { frame_id: header.frame_id, width: w, height: h, scale: header.scale,
      pixels, settings: this.state.preview, centres, sensor_dots: header.sensor_dots,
      residuals: header.residuals, outline: header.outline, status: header.status, tinted: guidance.tinted,
      targets: guidance.targets, last_targeted: this.lastTargeted };
    hooks.paints.push({ camera: this.index, frame_id: header.frame_id, width: w, painted_ms: painted,
      requested_at_ms: header.requested_at_ms, dots_at_ms: header.dots_at_ms, sent_at_ms: header.sent_at_ms });
    if (hooks.paints.length > PAINTS_KEPT) hooks.paints.splice(0, hooks.paints.length - PAINTS_KEPT);
  }

  drawGuidance(ctx, header) {
    const g = this.state.guidance;
    const W = this.state.width;
    const H = this.state.height;
    const drew = { tinted: 0, targets: [] };
    if (!g || !W || !H) return drew;
    const sx = header.width / W;
    const sy = header.height / H;
    const rows = g.grid.length;
    const cols = g.grid[0].length;
    const peak = Math.max(1, ...g.grid.flat());
    for (let r = 0; r < rows; r += 1) {
      for (let c = 0; c < cols; c += 1) {
        const n = g.grid[r][c];
        const x0 = (c * W) / cols * sx;
        const y0 = (r * H) / rows * sy;
        const cw = (W / cols) * sx;
        const ch = (H / rows) * sy;
        if (n > 0) {
          ctx.fillStyle = `rgba(40, 200, 90, ${0.12 + 0.25 * (n / peak)})`;
          ctx.fillRect(x0, y0, cw, ch);
          drew.tinted += 1;
        }
        if (g.next_cell && g.next_cell[0] === r && g.next_cell[1] === c) {
          drew.targets.push(this.target(ctx, x0, y0, cw, ch, "next"));
        }
      }
    }
    if (g.next_image_corner) {
      const [x, y, side] = g.next_image_corner.box;
      drew.targets.push(this.target(ctx, x * sx, y * sy, side * sx, side * sy, "here"));
    }
    return drew;
  }

  target(ctx, x, y, w, h, label) {
    ctx.save();
    ctx.setLineDash([6, 4]);
    ctx.strokeStyle = "#ff9900";
    ctx.lineWidth = 3;
    ctx.strokeRect(x + 1.5, y + 1.5, w - 3, h - 3);
    ctx.fillStyle = "#ff9900";
    ctx.font = "bold 14px system-ui, sans-serif";
    ctx.fillText(label, x + 6, y + 18);
    ctx.restore();
    return { label, x, y, w, h };
  }
}

function confirmDialog(text, onFlash) {
  const dialog = document.getElementById("confirm");
  document.getElementById("confirm-text").textContent = text;
  dialog.returnValue = "";
  dialog.onclose = () => {
    if (dialog.returnValue === "flash") onFlash();
  };
  dialog.showModal();
  document.getElementById("confirm-cancel").focus();
}

function flashable() {
  return [...panels.values()].filter((p) => p.state.result?.accepted && p.state.live);
}

function updateToolbar() {
  const accepted = flashable();
  const flashAll = document.getElementById("flash-all");
  flashAll.disabled = accepted.length === 0;
  flashAll.textContent = `Flash all accepted (${accepted.length})…`;
}

function onState(state) {
  let panel = panels.get(state.camera);
  if (!panel) {
    panel = new Panel(state.camera);
    panels.set(state.camera, panel);
    const container = document.getElementById("panels");
    const after = [...panels.keys()].filter((k) => k > state.camera).sort((a, b) => a - b)[0];
    container.insertBefore(panel.root, after === undefined ? null : panels.get(after).root);
  }
  const before = panel.state.status;
  panel.update(state);
  updateToolbar();
  const logged = [STATUS.SOLVED, STATUS.FLASHED, STATUS.VERIFIED];  // each adds a row to the station log
  if (before !== state.status && logged.includes(state.status)) loadHistory();
}

function onHello(msg) {
  document.getElementById("station-name").textContent = `· ${msg.station}`;
  const c = msg.constants;
  [STATUS, ACTION, MIN_VIEWS, PRESETS] = [c.statuses, c.actions, c.min_views, c.preview_presets];
}

function onPreview(buffer) {
  const length = new DataView(buffer).getUint32(0, true);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 4, length)));
  const panel = panels.get(header.camera);
  if (panel) panel.draw(header, new Uint8Array(buffer, 4 + length));
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  socket = new WebSocket(`${scheme}://${location.host}/ws${query}`);
  socket.binaryType = "arraybuffer";
  const linkState = document.getElementById("link-state");
  socket.onopen = () => { linkState.textContent = "connected to the station"; };
  socket.onmessage = (event) => {
    if (typeof event.data !== "string") return onPreview(event.data);
    const msg = JSON.parse(event.data);
    if (msg.type === "hello") onHello(msg);
    else if (msg.type === "state") onState(msg);
  };
  socket.onclose = () => {
    linkState.textContent = "the station is not answering (is dotcal ui still running?); retrying…";
    for (const p of panels.values()) {
      p.update({ ...p.state, status: STATUS.DISCONNECTED, live: false, busy: false, message: "no link to the station" });
    }
    setTimeout(connect, 2000);
  };
}

async function loadStation() {
  const state = document.getElementById("thresholds-state");
  try {
    const s = await get(`/api/station${query}`);
    document.getElementById("thresholds").value = s.thresholds ?? "";
    if (s.given) state.textContent = `this run judges by --accept ${s.given}`;
  } catch (err) {
    state.textContent = err.message;
  }
}

async function loadHistory() {
  const body = document.querySelector("#history tbody");
  try {
    const h = await get(`/api/history${query}`);
    body.replaceChildren(...h.rows.map((r) => el("tr", {},
      ...[r.time_utc, r.kind, r.serial, r.result, fmt(r.rms_px), r.sequence ?? "", r.operator ?? ""]
        .map((v) => el("td", { text: String(v ?? "") })))));
  } catch (err) {
    body.replaceChildren(el("tr", {}, el("td", { colspan: 7, text: err.message })));
  }
}

document.getElementById("thresholds-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  const state = document.getElementById("thresholds-state");
  try {
    const s = await post(`/api/station${query}`, { thresholds: document.getElementById("thresholds").value });
    state.textContent = `saved: ${s.thresholds || "(no thresholds)"}`;
  } catch (err) {
    state.textContent = `not saved: ${err.message}`;
  }
});
document.getElementById("history-refresh").addEventListener("click", loadHistory);
document.getElementById("calibrate-all").addEventListener("click", () => {
  for (const p of panels.values()) if (!p.buttons.calibrate.disabled) p.act(ACTION.CALIBRATE);
});
document.getElementById("flash-all").addEventListener("click", () => {
  const accepted = flashable();
  const names = accepted.map((p) => `${p.state.serial} on ${p.state.port}`).join(", ");
  confirmDialog(`Write the accepted calibrations into ${accepted.length} camera(s): ${names}?`, () => {
    for (const p of accepted) p.act(ACTION.FLASH);
  });
});

connect();
loadStation();
loadHistory();
