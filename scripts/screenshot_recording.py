"""Screenshot every tab of a recording's default blueprint in rerun's web viewer, headless.

    python scripts/screenshot_recording.py RUN.rrd OUTDIR [--wait 25] [--chromium chromium]

The recording is opened the way a person without a display would open it: rerun's web
viewer (``rerun --serve-web``, i.e. ``--web-viewer`` without launching the system's
browser) bound to 127.0.0.1 on free ports, loaded in headless Chromium (software
WebGL: ``--use-angle=swiftshader``, ``&renderer=webgl``). For each tab of the blueprint
the recording was written with, the same blueprint with that tab active is served next to
the recording (``rerun RUN.rrd TAB.rbl`` makes it the active blueprint), the page is
loaded, given ``--wait`` seconds to stream and draw, and captured through the Chrome
DevTools protocol as ``OUTDIR/<stem>-<k>-<tab>.png``. Every process the script started
(the ``rerun`` wrapper, the viewer it spawns, which outlives the wrapper, and Chromium with
its crash handler, which leaves the group) is ended before the script returns, also on
errors and Ctrl-C: each by its process group, and any stray by its command line naming
the script's private temporary directory.

Needs Chromium (Debian: ``apt-get install chromium``); not part of the test suite.
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import json
import os
import re
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from pathlib import Path

from marine_pbc.io.recording.reader import recording_blueprint

WINDOW = (1600, 1000)
"""Browser window [px]: wide enough for the 2-D and 3-D views side by side."""

CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--no-first-run", "--hide-scrollbars", "--mute-audio", "--disable-crash-reporter",
)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(argv: list[str], log: Path, env: dict[str, str] | None = None) -> subprocess.Popen:
    """``argv`` in a new session (its own process group, so that every child it spawns can
    be ended with it), output to ``log``."""
    with open(log, "ab") as out:
        return subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True, env=env)


def stop_strays(marker: str) -> None:
    """End the processes whose command line names ``marker`` (this run's private temporary
    directory, so they are ours): Chromium's crash handler leaves the process group."""
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes()
        except OSError:
            continue
        if marker.encode() in cmdline:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(int(proc.name), signal.SIGKILL)


def stop(proc: subprocess.Popen | None) -> None:
    """End ``proc``'s process group (the ids are ours: the group was created by :func:`start`)."""
    if proc is None:
        return
    for sig in (signal.SIGTERM, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, sig)
        try:
            proc.wait(timeout=5)
            # the group may still hold the viewer the wrapper spawned
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, 0)
                continue
            return
        except subprocess.TimeoutExpired:
            continue


def wait_port(port: int, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), 0.5):
            return
        time.sleep(0.2)
    raise RuntimeError(f"nothing listens on 127.0.0.1:{port} after {timeout:.0f} s")


class DevTools:
    """A minimal Chrome DevTools protocol client over a WebSocket (RFC 6455, stdlib only)."""

    def __init__(self, ws_url: str) -> None:
        u = urllib.parse.urlparse(ws_url)
        self.sock = socket.create_connection((u.hostname, u.port), 30)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET {u.path} HTTP/1.1\r\nHost: {u.hostname}:{u.port}\r\n"
                           "Upgrade: websocket\r\nConnection: Upgrade\r\n"
                           f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n")
                          .encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(4096)
            if not chunk:
                raise RuntimeError("DevTools closed the connection")
            head += chunk
        if b" 101 " not in head.split(b"\r\n", 1)[0]:
            raise RuntimeError(f"DevTools refused the WebSocket: {head[:80]!r}")
        self.buf = head.split(b"\r\n\r\n", 1)[1]
        self.next_id = 1

    def _read(self, n: int) -> bytes:
        while len(self.buf) < n:
            chunk = self.sock.recv(1 << 20)
            if not chunk:
                raise RuntimeError("DevTools closed the connection")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def _frame(self) -> tuple[int, bytes]:
        b0, b1 = self._read(2)
        length = b1 & 0x7F
        if length == 126:
            (length,) = struct.unpack(">H", self._read(2))
        elif length == 127:
            (length,) = struct.unpack(">Q", self._read(8))
        return b0, self._read(length)

    def call(self, method: str, timeout: float = 60.0, **params: object) -> dict:
        msg_id, self.next_id = self.next_id, self.next_id + 1
        data = json.dumps({"id": msg_id, "method": method, "params": params}).encode()
        mask = os.urandom(4)
        n = len(data)
        header = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else
                                  bytes([0x80 | 126]) + struct.pack(">H", n) if n < 65536 else
                                  bytes([0x80 | 127]) + struct.pack(">Q", n))
        self.sock.sendall(header + mask + bytes(c ^ mask[i % 4] for i, c in enumerate(data)))
        self.sock.settimeout(timeout)
        message = b""
        while True:
            b0, payload = self._frame()
            if b0 & 0x0F == 0x8:
                raise RuntimeError("DevTools closed the WebSocket")
            message += payload
            if not b0 & 0x80:
                continue  # a fragment: the rest follows
            reply, message = json.loads(message), b""
            if reply.get("id") == msg_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.sock.close()


SETTLE_EVERY_S = 4.0
"""Interval between the screenshots compared to decide that the page stopped changing [s]."""


def settled(tools: DevTools, wait: float, timeout: float,
            unwanted: bytes | None = None) -> bytes:
    """A screenshot once the page has drawn: after ``wait`` seconds, the first of two
    consecutive identical screenshots :data:`SETTLE_EVERY_S` apart that is not
    ``unwanted`` (rerun's welcome screen, which shows until the data arrive), or the last
    one at ``timeout``."""
    start = time.monotonic()
    time.sleep(wait)
    previous = None
    while True:
        png = base64.b64decode(tools.call("Page.captureScreenshot", timeout=120,
                                          format="png")["data"])
        if png == previous and png != unwanted:
            return png
        if time.monotonic() - start > timeout:
            print(f"screenshot_recording: the page did not settle in {timeout:.0f} s; "
                  "keeping the last screenshot", file=sys.stderr)
            return png
        previous = png
        time.sleep(SETTLE_EVERY_S)


def slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_").lower()[:40] or "tab"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("recording", type=Path)
    ap.add_argument("outdir", type=Path)
    ap.add_argument("--wait", type=float, default=15.0,
                    help="seconds to let each tab stream and draw before the first look")
    ap.add_argument("--timeout", type=float, default=180.0,
                    help="seconds after which a tab that keeps changing is taken as it is")
    ap.add_argument("--chromium", default="chromium")
    ap.add_argument("--rerun", default=str(Path(sys.executable).with_name("rerun")))
    ap.add_argument("--tabs", default=None, help="comma-separated tab numbers (default: all)")
    args = ap.parse_args(argv)
    # a background job ignores SIGINT: let SIGTERM, too, run the clean-up below
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    chromium = shutil.which(args.chromium)
    if chromium is None:
        print(f"screenshot_recording: {args.chromium!r} not found (apt-get install chromium)",
              file=sys.stderr)
        return 2
    if not args.recording.is_file():
        print(f"screenshot_recording: {args.recording} does not exist", file=sys.stderr)
        return 2
    args.outdir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="mpbc-shots-"))
    application_id, tab_names, blueprint_for = recording_blueprint(args.recording)
    wanted = (range(len(tab_names)) if args.tabs is None
              else [int(k) for k in args.tabs.split(",")])
    browser = server = None
    welcome: bytes | None = None
    written: list[Path] = []
    try:
        devtools_port = free_port()
        home = work / "home"  # Chromium's config and crash database: ours, and findable
        home.mkdir()
        browser = start([chromium, *CHROMIUM_FLAGS, f"--user-data-dir={work / 'profile'}",
                         f"--window-size={WINDOW[0]},{WINDOW[1]}",
                         f"--remote-debugging-port={devtools_port}",
                         "--remote-debugging-address=127.0.0.1", "about:blank"],
                        work / "chromium.log",
                        env={**os.environ, "HOME": str(home),
                             "XDG_CONFIG_HOME": str(home / ".config")})
        wait_port(devtools_port, 30)
        targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{devtools_port}/json"))
        page = next(t for t in targets if t.get("type") == "page")
        tools = DevTools(page["webSocketDebuggerUrl"])
        tools.call("Page.enable")
        tools.call("Emulation.setDeviceMetricsOverride", width=WINDOW[0], height=WINDOW[1],
                   deviceScaleFactor=1, mobile=False)
        for k in wanted:
            rbl = work / f"tab{k}.rbl"
            blueprint_for(k).save(application_id, str(rbl))
            grpc, web = free_port(), free_port()
            # --serve-web is --web-viewer without opening the system's browser (which
            # --web-viewer also does: a Chromium of its own, outside this script's control)
            server = start([args.rerun, "--serve-web", "--bind", "127.0.0.1",
                            "--port", str(grpc), "--web-viewer-port", str(web),
                            str(args.recording), str(rbl)], work / "rerun.log")
            wait_port(web, 60)
            wait_port(grpc, 60)
            if welcome is None:  # the viewer without data, to tell it from a loaded tab
                tools.call("Page.navigate", url=f"http://127.0.0.1:{web}/?renderer=webgl")
                welcome = settled(tools, args.wait, args.timeout)
            proxy = urllib.parse.quote(f"rerun+http://127.0.0.1:{grpc}/proxy", safe="")
            tools.call("Page.navigate", url=f"http://127.0.0.1:{web}/?url={proxy}&renderer=webgl")
            png = settled(tools, args.wait, args.timeout, unwanted=welcome)
            out = args.outdir / f"{args.recording.stem}-{k}-{slug(tab_names[k])}.png"
            out.write_bytes(png)
            written.append(out)
            print(f"wrote {out}")
            stop(server)
            server = None
        tools.close()
    finally:
        stop(server)
        stop(browser)
        stop_strays(str(work))
        shutil.rmtree(work, ignore_errors=True)
    return 0 if written else 1


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit(130)
