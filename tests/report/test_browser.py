"""The report in a real headless browser (Debian's chromium, driven over the DevTools pipe).

It must render with JavaScript disabled, every image must decode, nothing may be logged as an
error, nothing may be fetched from the network, and the page must not overflow sideways. A
full-page screenshot is kept in ``test-artifacts/``.

Without chromium the test is skipped, unless ``OGDENFIT_REQUIRE_BROWSER=1`` (CI), where a
missing browser fails it. ``OGDENFIT_CHROMIUM`` may name the binary.

The DevTools protocol runs over ``--remote-debugging-pipe`` (file descriptors 3 and 4,
NUL-separated JSON), so nothing beyond the Python standard library is needed.
"""

from __future__ import annotations

import base64
import json
import os
import select
import shutil
import subprocess
import tempfile
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest

from ogdenfit.pipeline.runner import run_scene
from ogdenfit.pipeline.scene_loader import bundled_scene_path, bundled_scenes, load_scene
from ogdenfit.report.builder import render, write_report

pytestmark = pytest.mark.browser

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"
TIMEOUT = 40.0

FALLBACK_SCENE = """
[scene]
title = "Browser check"
[data]
dataset = "synthetic_balloons"
[chamber]
law = "ogden2"
params = { mu = ["0.4 MPa", "7 kPa"], alpha = [1.3, 5.0] }
r0 = "10 mm"
d0 = "0.3 mm"
"""


def chromium() -> str:
    named = os.environ.get("OGDENFIT_CHROMIUM")
    if named:
        found = shutil.which(named)
    else:
        found = shutil.which("chromium") or shutil.which("chromium-browser")
    if not found:
        where = f" at {named}" if named else ""
        message = f"chromium not found{where} (Debian: apt-get install chromium)"
        if os.environ.get("OGDENFIT_REQUIRE_BROWSER") == "1":
            pytest.fail(f"{message}; OGDENFIT_REQUIRE_BROWSER=1 requires it")
        pytest.skip(message)
    return found


class DevTools:
    """A minimal DevTools-protocol client over chromium's ``--remote-debugging-pipe``."""

    def __init__(self, binary: str, profile: str) -> None:
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()
        args = [
            binary,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-extensions",
            "--no-first-run",
            "--no-default-browser-check",
            "--hide-scrollbars",
            "--mute-audio",
            f"--user-data-dir={profile}",
            "--remote-debugging-pipe",
            "--window-size=1100,900",
            "about:blank",
        ]
        # the pipe ends become fds 3 (commands in) and 4 (replies out) of chromium
        self.proc = subprocess.Popen(
            ["sh", "-c", 'exec "$@" 3<&0 4>&1 </dev/null >/dev/null', "sh", *args],
            stdin=to_chrome_r,
            stdout=from_chrome_w,
            stderr=subprocess.DEVNULL,
        )
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._buf = b""
        self._id = 0
        self.events: list[dict[str, Any]] = []

    def send(
        self, method: str, params: dict[str, Any] | None = None, session: str | None = None
    ) -> int:
        self._id += 1
        msg: dict[str, Any] = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_chrome, json.dumps(msg).encode() + b"\0")
        return self._id

    def _read(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("chromium did not answer in time")
            ready, _, _ = select.select([self._from_chrome], [], [], left)
            if ready:
                chunk = os.read(self._from_chrome, 1 << 20)
                if not chunk:
                    raise RuntimeError(f"chromium closed the pipe (exit {self.proc.poll()})")
                self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        return json.loads(raw)

    def call(
        self, method: str, params: dict[str, Any] | None = None, session: str | None = None
    ) -> dict[str, Any]:
        wanted = self.send(method, params, session)
        deadline = time.monotonic() + TIMEOUT
        while True:
            msg = self._read(deadline)
            if msg.get("id") == wanted:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def wait_for(self, event: str, session: str, since: int = 0) -> None:
        """Read until ``event`` arrives on ``session`` (among the events from ``since`` on)."""
        deadline = time.monotonic() + TIMEOUT
        while not any(
            e.get("method") == event and e.get("sessionId") == session for e in self.events[since:]
        ):
            self.events.append(self._read(deadline))

    def close(self) -> None:
        try:
            self.call("Browser.close")
        except Exception:  # already gone
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._to_chrome)
        os.close(self._from_chrome)


def report_under_test(tmp_path: Path) -> tuple[Path, tuple[str, ...]]:
    """The bundled default scene's report (its quick budgets), or a small fallback."""
    if "default" in bundled_scenes():
        scene = load_scene(bundled_scene_path("default"), quick=True)
    else:
        path = tmp_path / "browser.toml"
        path.write_text(textwrap.dedent(FALLBACK_SCENE), encoding="utf-8")
        scene = load_scene(path)
    run = run_scene(scene)
    out = write_report(render(run), tmp_path / "report.html", protect=scene.inputs())
    return out, run.stage_names


CHECKS = """
(() => {
  const imgs = Array.from(document.images).map(i => ({
      ok: i.complete && i.naturalWidth > 0 && i.naturalHeight > 0,
      w: i.naturalWidth, alt: i.alt}));
  const sections = Array.from(document.querySelectorAll('section[data-stage]')).map(s => ({
      stage: s.dataset.stage, height: s.getBoundingClientRect().height,
      visible: getComputedStyle(s).display !== 'none'}));
  const svgs = Array.from(document.querySelectorAll('svg')).map(s =>
      s.getBoundingClientRect().width);
  return JSON.stringify({
    title: document.title,
    scripts: document.scripts.length,
    imgs, sections, svgs,
    overflow: document.documentElement.scrollWidth - window.innerWidth,
    height: document.documentElement.scrollHeight,
    width: document.documentElement.scrollWidth,
    text: document.body.innerText.length});
})()
"""


def visit(tools: DevTools, sid: str, page: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Load ``page``; returns what :data:`CHECKS` measured and the events of this load."""
    since = len(tools.events)
    tools.call("Page.navigate", {"url": page.as_uri()}, session=sid)
    tools.wait_for("Page.loadEventFired", sid, since)
    result = tools.call(
        "Runtime.evaluate", {"expression": CHECKS, "returnByValue": True}, session=sid
    )
    return json.loads(result["result"]["value"]), tools.events[since:]


def problems(events: list[dict[str, Any]]) -> dict[str, list[Any]]:
    """Console errors, failed loads and requests for anything but the page's own file."""
    errors = [e["params"] for e in events if e.get("method") == "Runtime.exceptionThrown"]
    errors += [
        e["params"]["entry"]
        for e in events
        if e.get("method") == "Log.entryAdded" and e["params"]["entry"]["level"] == "error"
    ]
    errors += [
        e["params"]
        for e in events
        if e.get("method") == "Runtime.consoleAPICalled"
        and e["params"]["type"] in ("error", "assert")
    ]
    failed = [e["params"] for e in events if e.get("method") == "Network.loadingFailed"]
    urls = [
        e["params"]["request"]["url"]
        for e in events
        if e.get("method") == "Network.requestWillBeSent"
    ]
    return {"errors": errors, "failed": failed, "urls": urls}


#: a page with what the checks must catch: an image that does not decode, and one that is
#: not there (a failed load, logged as an error)
CONTROL_PAGE = """<!DOCTYPE html><html><head><title>control</title></head><body>
<img src="data:image/png;base64,iVBORw0KGgoAAAANSUhEUgAAAAEAAAAB" alt="truncated">
<img src="no-such-figure.png" alt="missing">
</body></html>
"""


def test_report_renders_in_headless_chromium(tmp_path):
    binary = chromium()
    report, stages = report_under_test(tmp_path)
    control = tmp_path / "control.html"
    control.write_text(CONTROL_PAGE, encoding="utf-8")
    profile = tempfile.mkdtemp(prefix="ogdenfit-chromium-", dir=tmp_path)
    tools = DevTools(binary, profile)
    try:
        target = tools.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        sid = tools.call("Target.attachToTarget", {"targetId": target, "flatten": True})[
            "sessionId"
        ]
        for method in ("Page.enable", "Runtime.enable", "Log.enable", "Network.enable"):
            tools.call(method, session=sid)
        tools.call("Emulation.setScriptExecutionDisabled", {"value": True}, session=sid)
        # the negative control first: the checks below must be able to fail
        control_info, control_events = visit(tools, sid, control)
        info, events = visit(tools, sid, report)
        height = min(int(info["height"]), 16000)
        tools.call(
            "Emulation.setDeviceMetricsOverride",
            {"width": 1100, "height": height, "deviceScaleFactor": 1, "mobile": False},
            session=sid,
        )
        shot = tools.call("Page.captureScreenshot", {"format": "png"}, session=sid)
    finally:
        tools.close()
    ARTIFACTS.mkdir(exist_ok=True)
    png = base64.b64decode(shot["data"])
    (ARTIFACTS / "report.png").write_bytes(png)
    shutil.copyfile(report, ARTIFACTS / "report.html")

    # the control page: both broken images, the failed load and its logged error are seen
    assert [i["ok"] for i in control_info["imgs"]] == [False, False], control_info["imgs"]
    found = problems(control_events)
    assert found["failed"] and found["errors"], found
    assert any(u.endswith("no-such-figure.png") for u in found["urls"])

    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert info["title"].endswith("ogdenfit report")
    assert info["scripts"] == 0
    assert [s["stage"] for s in info["sections"]] == list(stages)
    assert all(s["visible"] and s["height"] > 50 for s in info["sections"]), info["sections"]
    assert info["imgs"] or info["svgs"], "the report has figures"
    bad = [i for i in info["imgs"] if not i["ok"]]
    assert not bad, f"images that did not decode: {bad}"
    assert info["overflow"] <= 0, f"page is {info['overflow']} px wider than the window"
    assert info["text"] > 500

    found = problems(events)
    assert not found["errors"], f"console errors: {found['errors']}"
    assert not found["failed"], f"failed loads: {found['failed']}"
    assert found["urls"] and all(u.startswith(("file:", "data:")) for u in found["urls"])
    assert any(e.get("method") == "Page.loadEventFired" for e in events)
