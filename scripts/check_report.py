#!/usr/bin/env python3
"""Open a report's index.html in headless Chromium and check that everything it shows loads.

Called by scripts/check-report.sh (which installs Chromium and checks its arguments first):

    check_report.py INDEX_HTML SCREENSHOT_PNG [--chromium BIN] [--chromedriver BIN] [--timeout S]

Drives chromedriver through the W3C WebDriver HTTP API with the standard library only (urllib,
json): starts chromedriver on a free local port, opens a session on headless Chromium with a new
empty profile, loads the file:// URL, waits for the page and every image to finish loading, and
collects in the browser

- every <img>: loaded iff `complete` and `naturalWidth > 0` (a missing or undecodable file gives
  naturalWidth 0);
- every <object data> and <embed src>, and every <a href> to a .svg/.png: decoded by the browser
  in a fresh `Image()` (onload with a non-zero size, not onerror);
- every <a href> to a local file: the file must exist (a .json must also parse); every in-page
  `#fragment` link must name an element id of the page.

Then it takes a screenshot (window 1280 px wide, as tall as the page, at least 2000 px) and quits.
The session is deleted and chromedriver's process group killed on every exit path (normal, error,
SIGTERM/SIGINT/SIGHUP); a deadline bounds the whole check.

Exit status: 0 all loaded, 1 something broken (each named on stderr), 2 the check itself could not
run (browser failed to start, timeout, bad arguments).
"""

import argparse
import base64
import json
import os
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request

PROG = "check-report"

CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--hide-scrollbars",
    "--window-size=1280,2000",
]

WIDTH = 1280
MIN_HEIGHT = 2000
MAX_HEIGHT = 16000  # Chromium's texture limit is 16384; longer pages are cut there

# Runs in the page (WebDriver "execute/sync" awaits the returned promise). Waits for the document
# and every <img> to settle, probes object/embed/linked images with a fresh Image(), and returns
# what it saw; Python decides what is broken.
COLLECT_JS = r"""
return (async () => {
const probeTimeoutMs = arguments[0];
const settle = (img) => new Promise((resolve) => {
  if (img.complete) { resolve(); return; }
  const done = () => resolve();
  img.addEventListener('load', done, {once: true});
  img.addEventListener('error', done, {once: true});
  setTimeout(done, probeTimeoutMs);
});
const probe = (url) => new Promise((resolve) => {
  const im = new Image();
  const t = setTimeout(() => resolve({ok: false, why: 'timed out'}), probeTimeoutMs);
  im.onload = () => {
    clearTimeout(t);
    resolve({ok: im.naturalWidth > 0 && im.naturalHeight > 0, w: im.naturalWidth,
             h: im.naturalHeight, why: 'decoded to size 0'});
  };
  im.onerror = () => { clearTimeout(t); resolve({ok: false, why: 'the browser could not load or decode it'}); };
  im.src = url;
});
if (document.readyState !== 'complete') {
  await new Promise((r) => window.addEventListener('load', r, {once: true}));
}
const imgs = Array.from(document.images);
await Promise.all(imgs.map(settle));
const isImage = (u) => /\.(svg|png)$/i.test(new URL(u, document.baseURI).pathname);
const here = location.href.split('#')[0];
const out = {
  href: location.href,
  title: document.title,
  height: Math.max(document.documentElement.scrollHeight, document.body ? document.body.scrollHeight : 0),
  imgs: imgs.map((i) => ({attr: i.getAttribute('src'), url: i.currentSrc || i.src,
                         complete: i.complete, w: i.naturalWidth, h: i.naturalHeight})),
  embeds: [],
  links: [],
};
for (const o of document.querySelectorAll('object[data], embed[src]')) {
  const attr = o.tagName === 'OBJECT' ? o.getAttribute('data') : o.getAttribute('src');
  const url = new URL(attr, document.baseURI).href;
  out.embeds.push({tag: o.tagName.toLowerCase(), attr, url,
                   probe: isImage(url) ? await probe(url) : null});
}
const probed = {};
for (const a of document.querySelectorAll('a[href]')) {
  const attr = a.getAttribute('href');
  const url = a.href;
  const link = {attr, url, probe: null, fragment: null};
  const [base, frag] = [url.split('#')[0], url.includes('#') ? url.slice(url.indexOf('#') + 1) : null];
  if (base === here && frag !== null) {
    let id = frag;
    try { id = decodeURIComponent(frag); } catch (e) {}
    link.fragment = {id, found: id === '' || document.getElementById(id) !== null};
  } else if (url.startsWith('file:') && isImage(url)) {
    if (!(url in probed)) probed[url] = await probe(url);
    link.probe = probed[url];
  }
  out.links.push(link);
}
return out;
})();
"""


def log(msg):
    print(f"{PROG}: {msg}", file=sys.stderr, flush=True)


class CheckError(Exception):
    """The check could not run (not: the report is broken)."""


class Deadline:
    def __init__(self, seconds):
        self.end = time.monotonic() + seconds
        self.seconds = seconds

    def left(self):
        rest = self.end - time.monotonic()
        if rest <= 0:
            raise CheckError(f"gave up after {self.seconds:.0f} s (the whole check's time limit)")
        return rest


class WebDriver:
    def __init__(self, base, deadline):
        self.base = base
        self.deadline = deadline
        self.session = None

    def call(self, method, path, body=None, timeout=30.0):
        timeout = min(timeout, self.deadline.left())
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.base + path, data=data, method=method,
                                     headers={"Content-Type": "application/json; charset=utf-8"})
        try:
            with urllib.request.urlopen(req, timeout=timeout) as resp:
                payload = resp.read()
        except urllib.error.HTTPError as e:
            payload = e.read()
            try:
                val = json.loads(payload).get("value", {})
                msg = f"{val.get('error', e.code)}: {val.get('message', '')}".strip()
            except ValueError:
                msg = f"HTTP {e.code}: {payload[:300]!r}"
            raise CheckError(f"WebDriver {method} {path}: {msg.splitlines()[0] if msg else e.code}")
        except TimeoutError:
            raise CheckError(f"WebDriver {method} {path}: no answer within {timeout:.1f} s")
        except (urllib.error.URLError, OSError) as e:
            raise CheckError(f"WebDriver {method} {path}: {e}")
        return json.loads(payload).get("value") if payload else None

    def s(self, method, path, body=None, timeout=30.0):
        return self.call(method, f"/session/{self.session}{path}", body, timeout)


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def png_size(data):
    if data[:8] != b"\x89PNG\r\n\x1a\n" or data[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", data[16:24])


def file_path(url):
    """The local path of a file:// URL (None for any other scheme)."""
    p = urllib.parse.urlsplit(url)
    if p.scheme != "file":
        return None
    return urllib.request.url2pathname(p.path)


def check_local(url):
    """Why a linked local file is broken, or None when it is fine (or not a local file)."""
    path = file_path(url)
    if path is None:
        return None
    if not os.path.exists(path):
        return f"file {path} does not exist"
    if not os.path.isfile(path):
        return f"{path} is not a regular file"
    if not os.access(path, os.R_OK):
        return f"file {path} is not readable"
    if path.lower().endswith(".json"):
        try:
            with open(path, encoding="utf-8") as f:
                json.load(f)
        except (ValueError, UnicodeDecodeError) as e:
            return f"file {path} is not valid JSON ({e})"
    return None


def evaluate(seen):
    """(problems, n_images, n_links) from what the page script returned."""
    problems = []
    for i in seen["imgs"]:
        if i["complete"] and i["w"] > 0:
            continue
        why = check_local(i["url"]) or (
            "still loading at the time limit" if not i["complete"]
            else "the browser could not load or decode it (naturalWidth 0)")
        problems.append(f'<img src="{i["attr"]}">: {why}')
    for e in seen["embeds"]:
        attr = "data" if e["tag"] == "object" else "src"
        why = check_local(e["url"])
        if why is None and e["probe"] is not None and not e["probe"]["ok"]:
            why = e["probe"]["why"]
        if why:
            problems.append(f'<{e["tag"]} {attr}="{e["attr"]}">: {why}')
    for a in seen["links"]:
        why = None
        if a["fragment"] is not None:
            if not a["fragment"]["found"]:
                why = f'no element with id "{a["fragment"]["id"]}" on the page'
        else:
            why = check_local(a["url"])
            if why is None and a["probe"] is not None and not a["probe"]["ok"]:
                why = a["probe"]["why"]
        if why:
            problems.append(f'<a href="{a["attr"]}">: {why}')
    n_images = len(seen["imgs"]) + len(seen["embeds"])
    return problems, n_images, len(seen["links"])


def screenshot(wd, page_height, out):
    height = max(MIN_HEIGHT, min(page_height, MAX_HEIGHT))
    if page_height > MAX_HEIGHT:
        log(f"note: the page is {page_height} px tall; the screenshot stops at {MAX_HEIGHT} px")
    # The window rect is the outer size; headless Chromium still keeps some of it for its (unseen)
    # window frame, so measure the viewport and grow the window by the difference.
    wd.s("POST", "/window/rect", {"width": WIDTH, "height": height})
    inner = wd.s("POST", "/execute/sync", {
        "script": "return [window.innerWidth, window.innerHeight];", "args": []})
    dw, dh = max(0, WIDTH - inner[0]), max(0, height - inner[1])
    if dw or dh:
        wd.s("POST", "/window/rect", {"width": WIDTH + dw, "height": height + dh})
    # Let the resized page lay out and paint before the capture.
    wd.s("POST", "/execute/sync", {
        "script": "return new Promise(r => requestAnimationFrame(() => requestAnimationFrame(() => r(true))));",
        "args": []})
    png = base64.b64decode(wd.s("GET", "/screenshot", timeout=30))
    size = png_size(png)
    if size is None:
        raise CheckError("the WebDriver screenshot is not a PNG")
    tmp = out + ".tmp"
    with open(tmp, "wb") as f:
        f.write(png)
    os.replace(tmp, out)
    return size


def become_subreaper():
    """Adopt orphaned descendants (Linux PR_SET_CHILD_SUBREAPER), so that browser processes left
    by a killed chromedriver are ours to kill and reap rather than init's zombies."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def children():
    """Pids of this process's live children (from /proc)."""
    me, out = os.getpid(), []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == me and fields[0] != "Z":
            out.append(int(d))
    return out


def reap(seconds):
    """Reap exited children for up to `seconds`; True when none is left."""
    end = time.monotonic() + seconds
    while True:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return True
        if pid == 0:
            if time.monotonic() > end:
                return False
            time.sleep(0.05)


def stop_driver(driver):
    """SIGTERM chromedriver's process group (the browser runs in it), then SIGKILL whatever of it
    or of our adopted descendants is left, and reap them all."""
    try:
        os.killpg(driver.pid, signal.SIGTERM)
    except ProcessLookupError:
        pass
    try:
        driver.wait(timeout=5)
    except subprocess.TimeoutExpired:
        pass
    if reap(3):
        return
    try:
        os.killpg(driver.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    for pid in children():
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    reap(5)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("index")
    ap.add_argument("screenshot")
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--chromedriver", default="/usr/bin/chromedriver")
    ap.add_argument("--timeout", type=float, default=60.0, help="limit for the whole check, s")
    args = ap.parse_args()

    index = os.path.abspath(args.index)
    if not os.path.isfile(index):
        log(f"FAIL: {index} does not exist")
        return 1
    url = "file://" + urllib.request.pathname2url(index)
    deadline = Deadline(args.timeout)
    started = time.monotonic()

    work = tempfile.mkdtemp(prefix="check-report-")
    profile = os.path.join(work, "user-data")  # a new, empty Chromium profile
    driver_log = os.path.join(work, "chromedriver.log")
    driver = None
    wd = None

    def on_signal(signum, _frame):
        raise SystemExit(128 + signum)

    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, on_signal)
    become_subreaper()

    try:
        port = free_port()
        with open(driver_log, "wb") as logf:
            driver = subprocess.Popen(
                [args.chromedriver, f"--port={port}", "--allowed-ips=127.0.0.1"],
                stdin=subprocess.DEVNULL, stdout=logf, stderr=subprocess.STDOUT,
                # The browser's own temporary folders go into `work` too, removed whatever
                # happens (a killed browser leaves them behind).
                env=dict(os.environ, TMPDIR=work), start_new_session=True)
        wd = WebDriver(f"http://127.0.0.1:{port}", deadline)

        # chromedriver ready?
        ready_by = time.monotonic() + min(20.0, deadline.left())
        while True:
            if driver.poll() is not None:
                raise CheckError(f"chromedriver exited with status {driver.returncode} at start")
            try:
                if (wd.call("GET", "/status", timeout=2) or {}).get("ready"):
                    break
            except CheckError:
                pass
            if time.monotonic() > ready_by:
                raise CheckError("chromedriver did not become ready within 20 s")
            time.sleep(0.1)

        caps = {"capabilities": {"alwaysMatch": {
            "browserName": "chrome",
            "pageLoadStrategy": "normal",
            "timeouts": {"pageLoad": 30000, "script": 30000, "implicit": 0},
            "goog:chromeOptions": {
                "binary": args.chromium,
                "args": CHROMIUM_ARGS + [f"--user-data-dir={profile}"],
            },
        }}}
        value = wd.call("POST", "/session", caps, timeout=45)
        wd.session = value["sessionId"]
        browser = value.get("capabilities", {}).get("browserVersion", "?")

        wd.s("POST", "/url", {"url": url}, timeout=35)
        seen = wd.s("POST", "/execute/sync", {"script": COLLECT_JS, "args": [10000]}, timeout=35)
        if os.path.realpath(file_path(seen["href"]) or "") != os.path.realpath(index):
            raise CheckError(f"the browser shows {seen['href']}, not {url} (an error page?)")

        problems, n_images, n_links = evaluate(seen)
        if not seen["imgs"]:
            problems.append("index.html has no <img> at all (a report shows its plots as images)")
        shot_w, shot_h = screenshot(wd, int(seen["height"] or 0), args.screenshot)

        secs = time.monotonic() - started
        if problems:
            for p in problems:
                log(f"BROKEN {p}")
            log(f"FAIL: {len(problems)} broken (of {n_images} images, {n_links} links) in {index} "
                f"(Chromium {browser}, {secs:.1f} s); screenshot at {args.screenshot} "
                f"({shot_w}x{shot_h})")
            return 1
        print(f"{PROG}: {n_images} images, {n_links} links, all loaded; screenshot at "
              f"{args.screenshot} ({shot_w}x{shot_h}, Chromium {browser}, {secs:.1f} s)", flush=True)
        return 0
    except CheckError as e:
        log(f"error: {e}")
        if os.path.exists(driver_log):
            with open(driver_log, "rb") as f:
                tail = f.read()[-2000:].decode(errors="replace").strip()
            if tail:
                log("chromedriver log (end):\n" + tail)
        return 2
    finally:
        for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
            signal.signal(sig, signal.SIG_IGN)
        if wd is not None and wd.session is not None:
            try:
                wd.deadline = Deadline(10)  # quitting gets its own few seconds
                wd.call("DELETE", f"/session/{wd.session}", timeout=10)
            except CheckError:
                pass
        if driver is not None:
            stop_driver(driver)
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
