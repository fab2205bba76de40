"""Load a page in headless Chromium over the DevTools protocol (``--remote-debugging-pipe``).

No client library: the protocol is JSON messages separated by NUL bytes on two pipes (Chromium reads
commands on fd 3 and writes replies and events on fd 4). :func:`load_page` opens a page, waits for its
load event, and returns what a test needs: every console message, uncaught exception and log entry
(network failures are log entries of level "error"), and every ``<img>`` with its natural width.
"""

from __future__ import annotations

import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> str | None:
    """Path of a Chromium executable on PATH, or None."""
    for name in CANDIDATES:
        exe = shutil.which(name)
        if exe:
            return exe
    return None


class _Pipe:
    def __init__(self, exe: str, profile: str):
        to_chrome_r, self._w = os.pipe()
        self._r, from_chrome_w = os.pipe()
        args = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--no-default-browser-check",
                "--allow-file-access-from-files", "--remote-debugging-pipe", f"--user-data-dir={profile}"]
        # fd 3: commands to Chromium, fd 4: its replies and events
        cmd = " ".join(f"'{a}'" for a in args) + f" 3<&{to_chrome_r} 4>&{from_chrome_w}"
        self.proc = subprocess.Popen(["bash", "-c", f"exec {cmd}"], pass_fds=(to_chrome_r, from_chrome_w),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buf = b""
        self._id = 0
        self.events: list[dict] = []

    def send(self, method: str, params: dict | None = None, session: str | None = None, timeout: float = 30.0) -> dict:
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        while True:
            m = self.next(timeout)
            if m.get("id") == self._id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})

    def next(self, timeout: float) -> dict:
        end = time.monotonic() + timeout
        while b"\0" not in self._buf:
            left = end - time.monotonic()
            if left <= 0 or not select.select([self._r], [], [], left)[0]:
                raise TimeoutError("no reply from Chromium")
            chunk = os.read(self._r, 1 << 16)
            if not chunk:
                raise RuntimeError("Chromium closed its DevTools pipe")
            self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        m = json.loads(raw)
        if "method" in m:
            self.events.append(m)
        return m

    def wait_event(self, method: str, timeout: float) -> dict:
        for e in self.events:
            if e["method"] == method:
                return e
        end = time.monotonic() + timeout
        while True:
            m = self.next(max(0.01, end - time.monotonic()))
            if m.get("method") == method:
                return m

    def drain(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        try:
            while time.monotonic() < end:
                self.next(end - time.monotonic())
        except TimeoutError:
            pass

    def close(self) -> None:
        try:
            os.write(self._w, json.dumps({"id": 10**6, "method": "Browser.close"}).encode() + b"\0")
        except OSError:
            pass
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for fd in (self._r, self._w):
            try:
                os.close(fd)
            except OSError:
                pass


def load_page(path: str | Path, exe: str | None = None, settle_s: float = 1.0) -> dict:
    """Open ``path`` in headless Chromium; return ``{"console", "exceptions", "log", "images"}``.

    ``console``: ``[(type, text)]`` of every console call; ``exceptions``: texts of uncaught errors;
    ``log``: ``[(level, source, text, url)]`` of the browser's log (failed loads are "error");
    ``images``: ``[(src, complete, naturalWidth)]`` of every ``<img>`` after the load event.
    """
    exe = exe or find_chromium()
    if exe is None:
        raise FileNotFoundError("no Chromium executable on PATH")
    url = Path(path).resolve().as_uri()
    with tempfile.TemporaryDirectory(prefix="sskt-chromium-") as profile:
        pipe = _Pipe(exe, profile)
        try:
            target = pipe.send("Target.createTarget", {"url": "about:blank"})["targetId"]
            session = pipe.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            for domain in ("Page", "Runtime", "Log"):
                pipe.send(f"{domain}.enable", session=session)
            pipe.send("Page.navigate", {"url": url}, session=session)
            pipe.wait_event("Page.loadEventFired", timeout=30.0)
            pipe.drain(settle_s)
            expr = ("JSON.stringify(Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, "
                    "i.naturalWidth]))")
            res = pipe.send("Runtime.evaluate", {"expression": expr, "returnByValue": True}, session=session)
            images = [tuple(x) for x in json.loads(res["result"]["value"])]
        finally:
            pipe.close()
    console, exceptions, log = [], [], []
    for e in pipe.events:
        p = e.get("params", {})
        if e["method"] == "Runtime.consoleAPICalled":
            console.append((p.get("type"), " ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", []))))
        elif e["method"] == "Runtime.exceptionThrown":
            d = p.get("exceptionDetails", {})
            exceptions.append(d.get("exception", {}).get("description") or d.get("text", ""))
        elif e["method"] == "Log.entryAdded":
            en = p.get("entry", {})
            log.append((en.get("level"), en.get("source"), en.get("text"), en.get("url")))
    return {"console": console, "exceptions": exceptions, "log": log, "images": images}
