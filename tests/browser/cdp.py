"""A small driver of headless Chromium over the DevTools protocol, through the pipe that
`--remote-debugging-pipe` opens (file descriptors 3 and 4): no websocket, no package beyond
Python's standard library. Commands are JSON objects, each ended by a NUL byte."""

import json
import os
import subprocess
import tempfile
import time

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--no-first-run",
    "--hide-scrollbars",
    "--remote-debugging-pipe",
]


class Browser:
    """One browser process and one page, attached in flat mode."""

    def __init__(self, binary, width=1280, height=1400):
        self.profile = tempfile.TemporaryDirectory(prefix="twip-chromium-")
        to_chrome_r, self.to_chrome = os.pipe()
        self.from_chrome, from_chrome_w = os.pipe()
        # Chromium reads commands on fd 3 and answers on fd 4.
        os.dup2(to_chrome_r, 3 + 100)
        os.dup2(from_chrome_w, 4 + 100)

        def child():
            os.dup2(103, 3)
            os.dup2(104, 4)

        self.proc = subprocess.Popen(
            [binary, *FLAGS, f"--user-data-dir={self.profile.name}",
             f"--window-size={width},{height}", "about:blank"],
            # Python's descriptors are not inherited (PEP 446); 3 and 4, made by dup2 in the
            # child, are.
            close_fds=False,
            preexec_fn=child,
            stdout=subprocess.DEVNULL,
            stderr=None if os.environ.get("CDP_DEBUG") else subprocess.DEVNULL,
        )
        for fd in (to_chrome_r, from_chrome_w, 103, 104):
            os.close(fd)
        self.buffer = b""
        self.next_id = 0
        self.events = []
        self.session = None
        targets = self.call("Target.getTargets")["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.call(
            "Target.attachToTarget", targetId=page["targetId"], flatten=True
        )["sessionId"]

    def _send(self, message):
        os.write(self.to_chrome, json.dumps(message).encode() + b"\0")

    def _read(self, timeout):
        deadline = time.monotonic() + timeout
        while b"\0" not in self.buffer:
            if time.monotonic() > deadline:
                raise TimeoutError("no answer from Chromium")
            chunk = os.read(self.from_chrome, 1 << 16)
            if not chunk:
                raise RuntimeError("Chromium closed its pipe")
            self.buffer += chunk
        raw, self.buffer = self.buffer.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method, timeout=60, **params):
        """Sends a command and returns its result; events that arrive meanwhile are kept."""
        self.next_id += 1
        message = {"id": self.next_id, "method": method, "params": params}
        if self.session is not None:
            message["sessionId"] = self.session
        self._send(message)
        while True:
            m = self._read(timeout)
            if m.get("id") == self.next_id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            if "method" in m:
                self.events.append(m)

    def wait_event(self, method, timeout=60):
        """Waits for an event (or finds it among those kept)."""
        for i, e in enumerate(self.events):
            if e["method"] == method:
                return self.events.pop(i)
        deadline = time.monotonic() + timeout
        while True:
            m = self._read(max(0.1, deadline - time.monotonic()))
            if m.get("method") == method:
                return m
            if "method" in m:
                self.events.append(m)

    def evaluate(self, expression):
        """The value of a JavaScript expression in the page (thrown errors raise)."""
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def drain(self):
        """Collects the events that have arrived without a command."""
        os.set_blocking(self.from_chrome, False)
        try:
            while True:
                try:
                    chunk = os.read(self.from_chrome, 1 << 16)
                except BlockingIOError:
                    break
                if not chunk:
                    break
                self.buffer += chunk
        finally:
            os.set_blocking(self.from_chrome, True)
        while b"\0" in self.buffer:
            raw, self.buffer = self.buffer.split(b"\0", 1)
            m = json.loads(raw)
            if "method" in m:
                self.events.append(m)

    def close(self):
        try:
            self.session = None
            self._send({"id": 0, "method": "Browser.close", "params": {}})
        except OSError:
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        os.close(self.to_chrome)
        os.close(self.from_chrome)
        self.profile.cleanup()
