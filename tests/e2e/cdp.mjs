// What the browser scripts share: start `anacomp serve`, start headless
// Chromium with the DevTools protocol on a pipe (--remote-debugging-pipe:
// fds 3 and 4, one JSON message per NUL-terminated chunk; no WebSocket and
// no npm packages, so any Node.js from 18 on), and drive one page through a
// flattened session. Every child is killed by `cleanup` (also on exit).
import { spawn } from "node:child_process";
import { mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const children = [];
const profiles = [];

export function cleanup() {
  for (const c of children) if (c.exitCode === null && c.signalCode === null) c.kill("SIGKILL");
  for (const p of profiles) {
    try { rmSync(p, { recursive: true, force: true }); } catch (e) { /* gone already */ }
  }
}
process.on("exit", cleanup);

/// `anacomp serve ARGS... --port 0`; resolves to the address it prints.
export async function startServer(anacomp, args) {
  const p = spawn(anacomp, ["serve", ...args, "--port", "0"], { stdio: ["ignore", "pipe", "inherit"] });
  children.push(p);
  let out = "";
  p.stdout.on("data", (d) => (out += d.toString()));
  for (let i = 0; i < 300; i++) {
    const m = out.match(/http:\/\/[0-9.:]+\//);
    if (m) return m[0];
    if (p.exitCode !== null) break;
    await sleep(100);
  }
  throw new Error("the server did not print its address: " + out);
}

/// Headless Chromium on about:blank, and a session on its page:
/// `{ send(method, params), js(expr), onException(f) }`.
export async function openPage({ width = 1280, height = 1000 } = {}) {
  const profile = mkdtempSync(join(tmpdir(), "anacomp-e2e-"));
  profiles.push(profile);
  const p = spawn(process.env.CHROMIUM || "/usr/bin/chromium", [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-background-timer-throttling", "--disable-renderer-backgrounding",
    `--user-data-dir=${profile}`, "--remote-debugging-pipe", `--window-size=${width},${height}`,
    "about:blank",
  ], { stdio: ["ignore", "ignore", "ignore", "pipe", "pipe"] });
  children.push(p);
  const [, , , toBrowser, fromBrowser] = p.stdio;
  let id = 0, buf = "";
  const pending = new Map();
  const listeners = [];
  fromBrowser.on("data", (chunk) => {
    buf += chunk.toString();
    let z;
    while ((z = buf.indexOf("\0")) >= 0) {
      const msg = JSON.parse(buf.slice(0, z));
      buf = buf.slice(z + 1);
      if (msg.id && pending.has(msg.id)) {
        const { resolve, reject } = pending.get(msg.id);
        pending.delete(msg.id);
        msg.error ? reject(new Error(JSON.stringify(msg.error))) : resolve(msg.result);
      } else if (msg.method) {
        for (const l of listeners) l(msg);
      }
    }
  });
  const browser = (method, params = {}, sessionId) => new Promise((resolve, reject) => {
    pending.set(++id, { resolve, reject });
    toBrowser.write(JSON.stringify({ id, method, params, ...(sessionId ? { sessionId } : {}) }) + "\0");
  });
  let targets = [];
  for (let i = 0; i < 300 && !targets.length; i++) {
    try {
      targets = (await browser("Target.getTargets")).targetInfos.filter((t) => t.type === "page");
    } catch (e) { /* not up yet */ }
    if (!targets.length) await sleep(100);
  }
  if (!targets.length) throw new Error("Chromium opened no page");
  const { sessionId } = await browser("Target.attachToTarget", { targetId: targets[0].targetId, flatten: true });
  const send = (m, params) => browser(m, params, sessionId);
  const onException = (f) => listeners.push((m) => {
    if (m.sessionId === sessionId && m.method === "Runtime.exceptionThrown") {
      const d = m.params.exceptionDetails;
      f((d.exception && d.exception.description) || d.text);
    }
  });
  await send("Runtime.enable");
  await send("Page.enable");
  const js = async (expr) => {
    const r = await send("Runtime.evaluate", { expression: expr, awaitPromise: true, returnByValue: true });
    if (r.exceptionDetails) {
      const d = r.exceptionDetails;
      throw new Error(`${expr}: ${(d.exception && d.exception.description) || d.text}`);
    }
    return r.result.value;
  };
  return { send, js, onException };
}

/// Poll `expr` in the page until it is true or `ms` pass; the last value.
export async function poll(page, expr, ms) {
  const t0 = Date.now();
  let v;
  while (Date.now() - t0 < ms) {
    try { v = await page.js(expr); } catch (e) { v = e.message; }
    if (v === true) return { ok: true, v };
    await sleep(100);
  }
  return { ok: false, v };
}
