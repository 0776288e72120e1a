// brave-sim cue page: shows the calibration schedule the server sent, each event at its time on
// this page's own clock (performance.now() plus the offset to the server's clock, learnt from
// the round trip with the shortest delay), and posts back what it showed and when.
"use strict";

const COUNTDOWN_S = 3;    // seconds of countdown (fixation cross and digits) before each cue ...
const MIN_REST_S = 1;     // ... after at least this much of "rest" since the last cue ended
const LATE_S = 0.25;      // an event this recent when the schedule comes is shown now, as late
const QUICK_RTT_S = 0.01; // a round trip this short bounds the clock offset's error well enough
const SYMBOLS = { left: "\u2190", right: "\u2192", idle: "\u25CF" };
const CAPTIONS = { left: "imagine moving your left hand", right: "imagine moving your right hand",
                   idle: "relax, imagine nothing" };

const $ = (id) => document.getElementById(id);
let offset = null, rtt = Infinity;  // server seconds = page seconds + offset, from a round trip of rtt
let quickest = Infinity;            // the quickest round trip seen
let session = null, cues = [], timers = [], shown = new Set(), audio = null, ready = false;

const pageNow = () => performance.now() / 1000;
const serverNow = () => pageNow() + offset;

async function syncOnce() {
  const t0 = pageNow();
  const reply = await fetch("/time", { cache: "no-store" });
  const server = (await reply.json()).t;
  const t1 = pageNow();
  return { rtt: t1 - t0, offset: server - (t0 + t1) / 2 };
}

// `rounds` round trips, and more (up to `most`) while none was quick: a busy machine has some.
async function sync(rounds, most) {
  let best = null;
  for (let i = 0; i < most && (i < rounds || best.rtt > QUICK_RTT_S); i++) {
    const s = await syncOnce();
    if (best === null || s.rtt < best.rtt) best = s;
  }
  // a batch that only saw slow round trips (a busy machine) does not replace a good estimate
  if (offset === null || best.rtt <= 2 * quickest) {
    offset = best.offset; rtt = best.rtt; quickest = Math.min(quickest, rtt);
  }
}

function post(body) {
  return fetch("/ack", { method: "POST", headers: { "Content-Type": "application/json" },
                         body: JSON.stringify(body) }).catch(() => {});
}

function tone() {
  if (!audio || audio.state !== "running") return false;
  const osc = audio.createOscillator(), gain = audio.createGain();
  osc.frequency.value = 1000;
  gain.gain.setValueAtTime(0.2, audio.currentTime);
  gain.gain.exponentialRampToValueAtTime(0.001, audio.currentTime + 0.15);
  osc.connect(gain).connect(audio.destination);
  osc.start(audio.currentTime);
  osc.stop(audio.currentTime + 0.15);
  return true;
}

function paint(kind, symbol, caption, progress, line, extra) {
  $("stage").className = kind + (extra ? " " + extra : "");
  $("symbol").textContent = symbol;
  $("caption").textContent = caption;
  $("fill").style.width = (100 * progress).toFixed(1) + "%";
  $("line").textContent = line;
}

// A change is shown by the next animation frame: its callback's time (not the frame's own
// timestamp, which Chromium sets to the frame's start, up to a frame before the change); the
// timer's time if no frame comes (a hidden tab).
function whenPainted(fallback) {
  return new Promise((resolve) => {
    let done = false;
    requestAnimationFrame(() => { if (!done) { done = true; resolve(pageNow()); } });
    setTimeout(() => { if (!done) { done = true; resolve(fallback); } }, 100);
  });
}

const keyOf = (ev) => `${ev.session}:${ev.kind}:${ev.index}` + (ev.digit ? `:${ev.digit}` : "");

async function show(ev, acknowledge = true) {
  const key = keyOf(ev);
  if (shown.has(key) || ev.session !== session) return;
  shown.add(key);
  const fired = pageNow();
  const n = cues.length;
  let played = null;
  if (ev.kind === "countdown") {
    paint("countdown", "+", String(ev.digit), ev.index / n, `cue ${ev.index + 1} of ${n} next`);
  } else if (ev.kind === "cue") {
    const label = ev.label;
    paint("cue", SYMBOLS[label] || label, CAPTIONS[label] || `imagine ${label}`,
          (ev.index + 1) / n, `cue ${ev.index + 1} of ${n}: ${label}`, label);
    played = acknowledge ? tone() : null;   // no tone for a cue joined halfway
  } else if (ev.kind === "rest") {
    const last = ev.index === n - 1;
    paint("rest", "rest", last ? "last cue done" : "", (ev.index + 1) / n,
          last ? `${n} of ${n} cues done` : `cue ${ev.index + 2} of ${n} next`);
  } else if (ev.kind === "end") {
    timers.forEach(clearTimeout); timers = [];
    const early = shown.size && ![...shown].some((k) => k === `${session}:rest:${n - 1}`);
    paint("rest", early ? "stopped" : "done", early ? "the recording stopped" : "thank you",
          early ? $("fill").style.width.slice(0, -1) / 100 : 1,
          early ? "session stopped" : `session over: ${n} cues`);
  }
  if (!acknowledge) return;
  const painted = await whenPainted(fired);
  post({ session: ev.session, kind: ev.kind, index: ev.index, label: ev.label || null,
         digit: ev.digit || null, scheduled: ev.t, shown: painted + offset, tone: played,
         rtt: rtt, text: $("symbol").textContent, due_on_arrival: !!ev.due });
}

function at(ev) {
  const wait = () => {
    const left = ev.t - serverNow();
    if (left > 0.002) { timers.push(setTimeout(wait, Math.max(0, left * 1000 - 1))); return; }
    show(ev);
  };
  wait();
}

function plan(message) {
  timers.forEach(clearTimeout); timers = [];
  session = message.session; cues = message.cues;
  const events = [];
  let free = message.t_start;            // when the screen is next free for a countdown
  cues.forEach((c, i) => {
    for (let d = COUNTDOWN_S; d >= 1; d--) {
      if (c.t - d >= free - 1e-6) events.push({ kind: "countdown", index: i, digit: d, t: c.t - d });
    }
    events.push({ kind: "cue", index: i, label: c.label, t: c.t });
    events.push({ kind: "rest", index: i, t: c.end });
    free = c.end + MIN_REST_S;
  });
  const now = serverNow();
  const past = events.filter((e) => e.t < now - LATE_S);
  paint("rest", "rest", "get ready", 0, `${cues.length} cues`);
  if (past.length) {   // a page that joined late shows where the session is, without acknowledging
    const e = past[past.length - 1];
    past.forEach((p) => shown.add(keyOf({ ...p, session })));
    shown.delete(keyOf({ ...e, session }));
    show({ ...e, session }, false);
    $("line").textContent += ` (joined late)`;
  }
  // already due when the schedule came (a page that joined late, or the first countdown, due at
  // the start): shown at once and acknowledged as such, its lateness the joining's, not the page's
  events.filter((e) => e.t >= now - LATE_S).forEach((e) => at({ ...e, session, due: e.t <= now }));
}

function onMessage(message) {
  if (message.type === "start") plan(message);
  else if (message.type === "cue" && message.session === session) {
    // a cue the page's own timers missed (a stalled tab): shown now, late, and acknowledged so
    const c = cues[message.index];
    if (c) show({ kind: "cue", index: message.index, label: c.label, t: c.t, session });
  } else if (message.type === "end" && message.session === session) {
    show({ kind: "end", index: cues.length, t: message.t, session });
  }
}

async function main() {
  try {
    audio = new (window.AudioContext || window.webkitAudioContext)();
    if (audio.state !== "running") {
      const button = $("sound");
      button.hidden = false;
      button.onclick = () => audio.resume().then(() => { button.hidden = true; });
    }
  } catch (e) { audio = null; }
  await sync(8, 40);
  setInterval(() => sync(4, 12), 5000);
  const events = new EventSource("/events");
  events.onopen = () => {
    $("line").textContent = "connected";
    if (!ready) { ready = true; post({ kind: "ready" }); }
  };
  events.onerror = () => { $("line").textContent = "connection lost, retrying"; };
  events.onmessage = (e) => onMessage(JSON.parse(e.data));
}

main();
