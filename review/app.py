"""`drivelake review`: the marks, annotate and evaluate pages, served on 127.0.0.1 only.

A Starlette app: static pages and vendored Leaflet from review/static, JSON under /api, frames
as JPEG, recordings through the guarded Rerun web viewer (explorer/webviewer.py). Requests are
accepted for the hosts 127.0.0.1 and localhost only (a page elsewhere cannot reach the app by
DNS rebinding), and saves only as JSON (which a page on another origin cannot send without the
browser asking first, which the app never allows). Every error a page can meet comes back as
`{"error": "..."}` with a status, is shown in the page, and is printed on the command line.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.middleware import Middleware
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.requests import Request
from starlette.responses import JSONResponse, RedirectResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from drivelake.review import annotate, evaluate, marks
from drivelake.review.files import StaleRevision
from drivelake.warehouse import Lake

STATIC: Final = Path(__file__).parent / "static"
HOSTS: Final = ["127.0.0.1", "localhost"]


@dataclass(frozen=True)
class ReviewConfig:
    lake: Lake
    truth: Path  # folder of visits.csv / skipped.csv
    marks_out: Path
    osm: Path | None = None
    proposed: Path | None = None
    reviewer: str = ""  # default name in the pages
    viewer_assets: Path | None = None  # Rerun's web viewer files; None: no recording links


def _problem(status: int, message: str) -> JSONResponse:
    print(f"drivelake review: {message}", file=sys.stderr)
    return JSONResponse({"error": message}, status_code=status)


async def _json(request: Request) -> dict[str, Any]:
    if request.headers.get("content-type", "").split(";")[0] != "application/json":
        raise ValueError("saves are sent as application/json")
    body = await request.json()
    if not isinstance(body, dict):
        raise ValueError("the request body is not a JSON object")
    return body


def create_app(config: ReviewConfig) -> Starlette:
    frames = annotate.FrameCache(config.lake)
    clips = annotate.ClipCache(config.lake)
    evaluations = evaluate.Evaluations(config.lake, config.truth)
    sources = marks.MarksSources(config.lake, config.marks_out, config.osm, config.proposed)

    async def home(_request: Request) -> Response:
        return RedirectResponse("/static/index.html")

    async def settings(_request: Request) -> Response:
        return JSONResponse({"reviewer": config.reviewer, "lake": str(config.lake.root),
                             "truth": str(config.truth), "marks_out": str(config.marks_out),
                             "recordings": config.viewer_assets is not None})

    async def get_marks(_request: Request) -> Response:
        try:
            return JSONResponse(await run_in_threadpool(marks.page_data, sources))
        except marks.MarksPageError as exc:
            return _problem(409, str(exc))

    async def post_marks(request: Request) -> Response:
        try:
            body = await _json(request)
            new = await run_in_threadpool(
                marks.save_reviewed, config.marks_out, body.get("marks") or [],
                body.get("rejected") or [], str(body.get("reviewer") or ""),
                str(body.get("revision")))
        except StaleRevision as exc:
            return _problem(409, str(exc))
        except (marks.MarksPageError, ValueError) as exc:
            return _problem(400, str(exc))
        return JSONResponse({"revision": new, "file": str(config.marks_out)})

    async def get_visits(request: Request) -> Response:
        q = request.query_params
        try:
            per = int(q["per_signage"]) if q.get("per_signage") else None
            rows = await run_in_threadpool(annotate.sample_visits, config.lake, q.get("where"),
                                           per, int(q.get("seed") or 0))
        except (annotate.AnnotationError, ValueError) as exc:
            return _problem(400, str(exc))
        done = annotate.annotations(config.truth)
        for r in rows:
            saved = done.get(r["visit_id"])
            r["done"] = None if saved is None else ("skipped" if saved["skipped"] else "saved")
        return JSONResponse({"visits": rows})

    async def get_visit(request: Request) -> Response:
        visit_id = request.path_params["visit_id"]
        try:
            clip = await run_in_threadpool(annotate.visit_clip, config.lake, visit_id)
        except LookupError as exc:
            return _problem(404, str(exc))
        clip["saved"] = annotate.annotations(config.truth).get(visit_id)
        return JSONResponse(clip)

    async def get_frame(request: Request) -> Response:
        p = request.path_params
        try:
            clip = await run_in_threadpool(clips.get, p["visit_id"])
            frame = int(p["frame"])
            if p["camera"] not in ("scene", "cabin"):
                raise LookupError(f"no camera {p['camera']!r}")
            if p["camera"] == "scene":
                first, last = clip["start_frame"], clip["end_frame"]
            else:
                known = [c for c in clip["cabin_frames"] if c is not None]
                if not known:
                    raise LookupError(f"visit {p['visit_id']} has no cabin frames")
                first, last = min(known), max(known)
            jpeg = await run_in_threadpool(frames.jpeg, clip["drive_id"], p["camera"], first,
                                           last, frame)
        except LookupError as exc:
            return _problem(404, str(exc))
        return Response(jpeg, media_type="image/jpeg",
                        headers={"Cache-Control": "private, max-age=3600"})

    async def post_annotation(request: Request) -> Response:
        try:
            body = await _json(request)
            out = await run_in_threadpool(annotate.save_annotation, config.lake, config.truth,
                                          body, str(body.get("annotator") or ""))
        except LookupError as exc:
            return _problem(404, f"{exc}; nothing saved")
        except annotate.Conflict as exc:
            return _problem(409, str(exc))
        except ValueError as exc:  # AnnotationError and a malformed body
            return _problem(400, str(exc))
        return JSONResponse(out)

    async def get_evaluation(_request: Request) -> Response:
        result = await run_in_threadpool(evaluations.get, True)
        return JSONResponse({k: v for k, v in result.items() if k != "figure10"})

    async def get_figure10(_request: Request) -> Response:
        result = await run_in_threadpool(evaluations.get, False)
        if "figure10" not in result:
            return _problem(404, result.get("message", "no evaluation yet"))
        return Response(result["figure10"], media_type="image/png")

    routes = [
        Route("/", home), Route("/api/settings", settings),
        Route("/api/marks", get_marks), Route("/api/marks", post_marks, methods=["POST"]),
        Route("/api/visits", get_visits), Route("/api/visits/{visit_id}", get_visit),
        Route("/api/visits/{visit_id}/{camera}/{frame:int}.jpg", get_frame),
        Route("/api/annotations", post_annotation, methods=["POST"]),
        Route("/api/evaluation", get_evaluation), Route("/api/figure10.png", get_figure10),
        Mount("/static", StaticFiles(directory=STATIC)),
    ]
    if config.viewer_assets is not None:
        from drivelake.explorer.view import record, scan_threshold_deg
        from drivelake.explorer.webviewer import viewer_routes

        def recording(visit_id: str) -> Path:
            from drivelake.explorer.data import ViewError

            try:
                threshold = scan_threshold_deg(config.lake)
                return record(config.lake, visit_id, None, False, threshold)[0]
            except ViewError as exc:
                raise LookupError(str(exc)) from None

        routes += viewer_routes(config.viewer_assets, recording)
    return Starlette(routes=routes,
                     middleware=[Middleware(TrustedHostMiddleware, allowed_hosts=HOSTS)])

