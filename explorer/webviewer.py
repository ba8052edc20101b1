"""Rerun's web viewer, served by drivelake on 127.0.0.1 with nothing fetched from outside.

Rerun's own `--web-viewer` page loads a font from a font CDN, checks a code host for a newer
release, sends usage analytics, and its map view fetches tiles from a public tile server (which
would tell that server where a participant drove). So drivelake serves the viewer itself:
the viewer's files (`index.html`, `re_viewer.js`, `re_viewer_bg.wasm`), which ship inside the
rerun-sdk wheel, are copied once from a `rerun --web-viewer` bound to 127.0.0.1 into a local
cache; the page is served with the font links removed, a guard that refuses any request to a
host other than this one (and lists it in `window.drivelakeRefused`), and a
Content-Security-Policy that lets the browser connect to this machine only. Recordings are
served over HTTP from the same origin. The explorer's map is drawn in local metres
(explorer/record.py), never on web tiles.
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import time
import urllib.error
import urllib.request
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path
from typing import Final
from urllib.parse import quote

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import (
    FileResponse,
    HTMLResponse,
    PlainTextResponse,
    RedirectResponse,
    Response,
)
from starlette.routing import Route

LOCALHOST: Final = "127.0.0.1"
ASSETS: Final = ("index.html", "re_viewer.js", "re_viewer_bg.wasm", "favicon.ico")
CACHE_ENV: Final = "DRIVELAKE_CACHE"
CSP: Final = ("default-src 'self' 'unsafe-inline' 'unsafe-eval' 'wasm-unsafe-eval' blob: data:; "
              "connect-src 'self' blob: data: http://127.0.0.1:* ws://127.0.0.1:*; "
              "img-src 'self' blob: data:; font-src 'self' data:")
# Runs before the viewer: every fetch or XHR to another host is refused before it leaves the
# page (rerun 0.41's viewer tries its analytics and a release check even where the page says
# analytics are off) and listed in window.drivelakeRefused.
GUARD: Final = """<script>
  window.drivelakeRefused = [];
  (function () {
    const local = (u) => {
      const url = new URL(u instanceof Request ? u.url : String(u), location.href);
      return ["blob:", "data:"].includes(url.protocol) || url.host === location.host
        || url.hostname === "127.0.0.1";
    };
    const fetch0 = window.fetch.bind(window);
    window.fetch = (u, opts) => {
      if (local(u)) return fetch0(u, opts);
      window.drivelakeRefused.push(String(u instanceof Request ? u.url : u));
      return Promise.reject(new TypeError("drivelake: requests leave this machine never"));
    };
    const open0 = XMLHttpRequest.prototype.open;
    XMLHttpRequest.prototype.open = function (method, u, ...rest) {
      if (!local(u)) { window.drivelakeRefused.push(String(u)); u = "about:blank"; }
      return open0.call(this, method, u, ...rest);
    };
  })();
</script>"""
FONT_LINK: Final = re.compile(r"<link\b[^>]*?fonts\.(?:googleapis|gstatic)\.com[^>]*>", re.S)
OFFSITE_SCRIPT: Final = re.compile(r"script\.src\s*=\s*\"https?://[^\"]*\";")


class WebViewerError(RuntimeError):
    """The viewer's files could not be prepared; the message says why."""


def cache_dir() -> Path:
    """`$DRIVELAKE_CACHE/rerun-web-<version>`, else under ~/.cache/drivelake."""
    base = Path(os.environ.get(CACHE_ENV) or Path.home() / ".cache" / "drivelake")
    return base / f"rerun-web-{version('rerun-sdk')}"


def free_port() -> int:
    with socket.socket() as s:
        s.bind((LOCALHOST, 0))
        return s.getsockname()[1]


def _download(base: str, name: str, dest: Path, deadline: float) -> None:
    while True:
        try:
            with urllib.request.urlopen(f"{base}/{name}", timeout=30) as response:
                data = response.read()
            break
        except (urllib.error.URLError, ConnectionError):
            if time.monotonic() > deadline:
                raise WebViewerError(f"rerun's web viewer did not answer on {base}") from None
            time.sleep(0.2)
    part = dest.with_name(f".{dest.name}.part")
    part.write_bytes(data)
    part.replace(dest)


def viewer_assets(rerun_cmd: list[str], folder: Path | None = None) -> Path:
    """The folder holding the viewer's files, copied from a local `rerun --web-viewer` the
    first time (a few seconds; nothing leaves the machine)."""
    folder = folder or cache_dir()
    if all((folder / name).is_file() for name in ASSETS):
        return folder
    folder.mkdir(parents=True, exist_ok=True)
    web, grpc = free_port(), free_port()
    proc = subprocess.Popen([*rerun_cmd, "--web-viewer", "--bind", LOCALHOST,
                             "--web-viewer-port", str(web), "--port", str(grpc)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        for name in ASSETS:
            _download(f"http://{LOCALHOST}:{web}", name, folder / name, deadline)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    return folder


def patched_index(html: str) -> str:
    """Rerun's page without its font links and off-site scripts, with the guard first."""
    if "<head>" not in html or "re_viewer.js" not in html:
        raise WebViewerError("rerun's index.html has changed shape: cannot guard it")
    html = OFFSITE_SCRIPT.sub('script.src = "about:blank";', FONT_LINK.sub("", html))
    return html.replace("<head>", "<head>\n" + GUARD, 1)


def viewer_url(base_url: str, recording_url: str) -> str:
    """The page address that opens `recording_url` (served by the same app)."""
    return (f"{base_url.rstrip('/')}/rerun/index.html?url={quote(recording_url, safe='')}"
            "&hide_welcome_screen&persist=false")


def viewer_routes(assets: Path, recording: Callable[[str], Path]) -> list[Route]:
    """Routes under /rerun/: the guarded page, the viewer's files and `recordings/<name>.rrd`
    (`recording(name)` returns its path, writing it first if need be; a LookupError or
    ValueError from it is the 404's message)."""
    index = patched_index((assets / "index.html").read_text())

    async def page(_request: Request) -> Response:
        return HTMLResponse(index, headers={"Content-Security-Policy": CSP,
                                            "Cache-Control": "no-store"})

    async def asset(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in ASSETS:
            return PlainTextResponse(f"no viewer file {name!r}", status_code=404)
        media = "application/wasm" if name.endswith(".wasm") else None
        return FileResponse(assets / name, media_type=media)

    async def rrd(request: Request) -> Response:
        try:
            path = await run_in_threadpool(recording, request.path_params["name"])
        except (LookupError, ValueError) as exc:
            return PlainTextResponse(str(exc), status_code=404)
        return FileResponse(path, media_type="application/octet-stream")

    return [Route("/rerun/index.html", page), Route("/rerun/recordings/{name}.rrd", rrd),
            Route("/rerun/{name}", asset)]


def serve(app: Starlette, port: int) -> None:
    """Serve `app` on 127.0.0.1:`port` until Ctrl-C (never on another interface)."""
    import uvicorn

    uvicorn.run(app, host=LOCALHOST, port=port, log_level="warning")


def recording_app(path: Path, assets: Path) -> Starlette:
    """`drivelake view --serve`: the guarded viewer, opening one recording at /."""
    def only(name: str) -> Path:
        if name != path.stem:
            raise LookupError(f"no recording {name!r} here (this viewer serves {path.stem})")
        return path

    async def home(request: Request) -> Response:
        base = str(request.base_url).rstrip("/")
        return RedirectResponse(viewer_url(base, f"{base}/rerun/recordings/{quote(path.stem)}.rrd"))

    return Starlette(routes=[Route("/", home), *viewer_routes(assets, only)])
