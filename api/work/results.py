"""A done job's result over HTTP: the media type the Accept header prefers among those its kind
offers (:mod:`api.work.kinds`: a plan's result as JSON; a table as JSON lines, paged, Parquet or an SVG
map), and the body encoded in it."""

from __future__ import annotations

import asyncio
import io
import json
from typing import Any

from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException

from planner.model.schema import shown

from .jobs import JobService
from .kinds import job_kind

JSON = "application/json"
NDJSON = "application/x-ndjson"
PARQUET = "application/vnd.apache.parquet"
SVG = "image/svg+xml"
TABLE_TYPES = (NDJSON, PARQUET, SVG)
#: rows per page of JSON lines, by default and at most
DEFAULT_PAGE = 1000
MAX_PAGE = 100_000


def media(accept: str, offered: tuple[str, ...]) -> str | None:
    """The offered type the Accept header prefers (RFC 9110: each offered type takes the q of the
    most specific range that matches it, q = 0 refuses it; ties go to the order of ``offered``);
    no header: the first offered. Case-insensitive."""
    if not accept.strip():
        return offered[0]
    ranges: list[tuple[str, float]] = []
    for item in accept.lower().split(","):
        name, *params = (p.strip() for p in item.split(";"))
        q = 1.0
        for p in params:
            if p.startswith("q="):
                try:
                    q = float(p[2:])
                except ValueError:
                    q = 0.0
                if not 0.0 <= q <= 1.0:  # also NaN
                    q = 0.0
        if name:
            ranges.append((name, q))
    best: tuple[float, int, str] | None = None
    for n, o in enumerate(offered):
        specificity = {o: 3, o.split("/")[0] + "/*": 2, "*/*": 1}
        matches = [(specificity[r], q) for r, q in ranges if r in specificity]
        if not matches:
            continue
        q = max(matches)[1]  # the most specific range decides
        if q > 0 and (best is None or (q, -n) > best[:2]):
            best = (q, -n, o)
    return best[2] if best else None


async def response(jobs: JobService, job: dict[str, Any], accept: str, offset: int, limit: int | None,
                   table: str | None = None) -> Response:
    """The result of the done ``job`` as the Accept header asks (406 if it refuses every type);
    ``table``: which of a result's tables (a design job's ``designs`` or ``evaluations``), 422 if
    it has no such table."""
    job_id, kind = job["id"], job_kind(job["kind"])
    types = TABLE_TYPES if kind.table else (JSON,)
    spec = None
    if kind.table and (kind.tables or kind.title):
        spec = await asyncio.to_thread(jobs.store.spec, job_id)
    sections = kind.sections(spec, int(job["row_count"] or 0)) if kind.table else {}
    if table is not None and table not in sections:
        raise HTTPException(422, f"table: a {kind.name} job's result has no table {shown(table)}"
                                 + (f" (one of {', '.join(sections)})" if kind.tables else " (it is one table)"))
    name = table or next(iter(sections), "")
    if kind.tables is not None and sections and name != next(iter(sections)):
        types = (NDJSON, PARQUET)  # a result's second table (a design's evaluations) has no picture
    chosen = media(accept, types)
    if chosen is None:
        what = types[0] if len(types) == 1 else f"one of {', '.join(types)}"
        which = f"{kind.name} job's {name} table" if kind.tables else f"{kind.name} job's result"
        raise HTTPException(406, f"Accept: a {which} is {what} (got {shown(accept)})")
    if chosen == JSON:
        return JSONResponse(await jobs.plan_result(job_id))
    start, total = sections[name]
    headers = {"X-Total-Count": str(total)}
    if kind.tables is not None:
        headers["X-Table"] = name
    link = f"&table={name}" if table is not None else ""

    async def rows(lo: int, n: int) -> list[str]:
        return await jobs.rows(job_id, start + lo, max(0, min(n, total - lo)))

    if chosen == NDJSON:
        size = limit or DEFAULT_PAGE
        texts = await rows(offset, size)
        if offset + len(texts) < total:
            headers["Link"] = (f'</v1/jobs/{job_id}/result?offset={offset + len(texts)}&limit={size}{link}>; '
                               'rel="next"')
        return Response("".join(t + "\n" for t in texts), media_type=NDJSON, headers=headers)
    rows_ = [json.loads(t) for t in await rows(offset, limit or max(total, 1))]
    if chosen == PARQUET:
        return Response(await asyncio.to_thread(parquet, rows_), media_type=PARQUET, headers=headers)
    from planner.draw.render_batch import table_svg

    title = kind.title(spec) if kind.title is not None and spec is not None else f"{kind.name} {job_id}"
    try:
        extra = kind.picture(spec) if kind.picture is not None and spec is not None else {}
        svg = await asyncio.to_thread(table_svg, rows_, title, **extra) if rows_ else _empty_svg(kind.name)
    except ValueError as exc:  # e.g. a page of designs that all have an error: nothing to draw
        svg = _message_svg(f"nothing to draw: {exc}")
    return Response(svg, media_type=SVG, headers=headers)


def parquet(rows: list[dict[str, Any]]) -> bytes:
    """The rows as Parquet (:func:`planner.batch.runner.parquet_table`: list and object cells, and a
    column whose values mix types, as JSON text, named in the schema metadata)."""
    import pyarrow.parquet as pq

    from planner.batch.runner import parquet_table

    buf = io.BytesIO()
    pq.write_table(parquet_table(rows), buf)
    return buf.getvalue()


def _empty_svg(kind: str) -> str:
    return _message_svg(f"no rows: an empty {kind} table")


def _message_svg(text: str) -> str:
    from xml.sax.saxutils import escape

    width = max(320, 8 * len(text) + 20)
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="60" viewBox="0 0 {width} 60">'
            f'<text x="10" y="34" font-family="sans-serif" font-size="14">{escape(text)}</text></svg>')
