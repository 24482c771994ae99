"""Fetch OSM features for a bounding box from the live Overpass API through osmnx.

The result has exactly the columns of :func:`gotpr.osm.extract.read_extract`, so
the pipeline treats a live city and a local extract alike.

osmnx does the query building, the geometry assembly and the response cache
(one JSON file per query under ``cache_dir``). Its request loop is not safe to
use as is: on HTTP 429/504 it sleeps 55 s and retries without limit, it polls
``/status`` with an unbounded wait, and it writes cache files in place. While a
fetch runs, this module therefore

* attaches a ``requests`` response hook (through ``ox.settings.requests_kwargs``)
  that turns 429/5xx answers and Overpass ``remark`` answers into exceptions
  before osmnx can loop on them or cache them, and retries here with a capped,
  exponential backoff;
* turns off osmnx's ``/status`` polling and DNS-over-HTTPS fallback;
* swaps osmnx's cache writer for one that writes a temporary file and renames
  it, so an interrupted run never leaves a half-written cache file;

and restores every osmnx setting (and ``socket.getaddrinfo``, which osmnx
patches) afterwards. Calls are serialized by a lock because those settings are
process-global.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import socket
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import geopandas as gpd
import numpy as np
import osmnx as ox
import pandas as pd
import requests
from osmnx import _http as ox_http
from osmnx._errors import InsufficientResponseError, ResponseStatusCodeError

from gotpr import settings
from gotpr.errors import EmptyAreaError, OverpassError
from gotpr.osm.extract import check_bbox, features_frame, tags_json
from gotpr.store import locks
from gotpr.store.atomic import atomic_file

log = logging.getLogger(__name__)

#: Public Overpass instance used when no endpoint is given.
_DEFAULT_ENDPOINT = "https://overpass-api.de/api"

#: Server-side query timeout written into the query. It stays fixed (unless the
#: client waits longer) so that the cache key does not depend on ``timeout_s``.
_SERVER_TIMEOUT_S = 180

#: Longest wait honoured from a ``Retry-After`` header, in seconds.
_MAX_RETRY_AFTER_S = 60.0

_LOCK = threading.Lock()

# osmnx settings this module changes during a call and restores afterwards.
_SETTINGS = (
    "use_cache",
    "cache_folder",
    "cache_only_mode",
    "overpass_url",
    "overpass_settings",
    "overpass_rate_limit",
    "requests_timeout",
    "requests_kwargs",
    "doh_url_template",
)


class _RetryableStatus(Exception):
    """An HTTP status worth retrying (429 or 5xx), raised from the response hook."""

    def __init__(self, status: int, reason: str, retry_after: float | None) -> None:
        super().__init__(f"HTTP {status} {reason}".strip())
        self.status = status
        self.retry_after = retry_after


class _RemarkError(Exception):
    """The Overpass server answered 200 but with a ``remark`` (a runtime error)."""


def _retry_after(response: requests.Response) -> float | None:
    value = response.headers.get("Retry-After")
    try:
        return min(float(value), _MAX_RETRY_AFTER_S) if value is not None else None
    except ValueError:
        return None  # an HTTP date; the exponential backoff is used instead


def _check_response(response: requests.Response, *args: Any, **kwargs: Any) -> requests.Response:
    """``requests`` response hook: raise on answers osmnx would loop on or cache.

    Raises
    ------
    _RetryableStatus
        HTTP 429 or 5xx.
    OverpassError
        Any other non-2xx status (a bad query will not improve by retrying).
    _RemarkError
        A JSON body with a top-level ``remark`` (e.g. "runtime error: Query timed out").
    """
    status = response.status_code
    if status == 429 or status >= 500:
        raise _RetryableStatus(status, response.reason or "", _retry_after(response))
    if not response.ok:
        raise OverpassError(
            f"Overpass at {response.url} answered HTTP {status} {response.reason}: "
            f"{response.text[:300]}"
        )
    # cheap byte test first: parsing every large response twice would be wasteful
    if b'"remark"' in response.content:
        try:
            body = response.json()
        except ValueError:
            body = None  # osmnx reports the unparseable body itself
        if isinstance(body, dict) and "remark" in body:
            raise _RemarkError(str(body["remark"]))
    return response


def _atomic_save_to_cache(url: str, response_json: Any, ok: bool) -> None:  # noqa: FBT001
    """Replacement for osmnx's cache writer: same file name, written atomically."""
    if not ok or (isinstance(response_json, dict) and "remark" in response_json):
        return
    target = ox_http._resolve_cache_filepath(url)
    # the temporary name does not end in ".json", so osmnx never reads it as a hit
    with atomic_file(target, keep_suffix=False) as tmp:
        tmp.write_text(json.dumps(response_json), encoding="utf-8")


@contextlib.contextmanager
def _osmnx_configured(endpoint: str, cache_dir: Path, timeout_s: float) -> Iterator[None]:
    """Point osmnx at ``endpoint`` and ``cache_dir`` for the block, then restore it all."""
    saved = {name: getattr(ox.settings, name) for name in _SETTINGS}
    saved_getaddrinfo = socket.getaddrinfo
    saved_save = ox_http._save_to_cache
    try:
        ox.settings.use_cache = True
        ox.settings.cache_folder = str(cache_dir)
        ox.settings.cache_only_mode = False
        ox.settings.overpass_url = endpoint
        server_timeout = max(_SERVER_TIMEOUT_S, math.ceil(timeout_s))
        ox.settings.overpass_settings = f"[out:json][timeout:{server_timeout}]{{maxsize}}"
        # our own capped backoff replaces osmnx's unbounded /status wait
        ox.settings.overpass_rate_limit = False
        ox.settings.requests_timeout = timeout_s
        ox.settings.requests_kwargs = {"hooks": {"response": [_check_response]}}
        # offline, the DoH fallback would be one more request to a host we cannot reach
        ox.settings.doh_url_template = None
        ox_http._save_to_cache = _atomic_save_to_cache
        yield
    finally:
        ox_http._save_to_cache = saved_save
        socket.getaddrinfo = saved_getaddrinfo
        for name, value in saved.items():
            setattr(ox.settings, name, value)


def _purge_unreadable_cache(cache_dir: Path) -> int:
    """Delete cache files that are not valid JSON (left by an older, non-atomic writer)."""
    removed = 0
    for path in cache_dir.glob("*.json"):
        try:
            json.loads(path.read_text(encoding="utf-8"))
        except (ValueError, OSError):
            path.unlink(missing_ok=True)
            removed += 1
    _purge_stale_tmp(cache_dir)
    return removed


def _normalize_endpoint(endpoint: str | None) -> str:
    url = (endpoint or _DEFAULT_ENDPOINT).rstrip("/")
    # accept the full interpreter URL too; osmnx appends "/interpreter" itself
    return url.removesuffix("/interpreter")


def fetch_overpass(
    bbox: Sequence[float],
    cache_dir: str | Path,
    *,
    endpoint: str | None = None,
    tag_keys: Sequence[str] = settings.TAG_KEYS,
    max_retries: int = 3,
    backoff_s: float = 1.0,
    timeout_s: float = 180,
) -> gpd.GeoDataFrame:
    """Fetch the features in a bounding box from Overpass, cached on disk.

    Parameters
    ----------
    bbox
        ``(south, west, north, east)`` in degrees (same order as
        :func:`gotpr.osm.extract.read_extract`).
    cache_dir
        Folder for osmnx's response cache; a repeated query is answered from it
        without a request.
    endpoint
        Overpass API base URL (``.../api``); default :data:`_DEFAULT_ENDPOINT`.
    tag_keys
        An element is kept when it has one of these keys or a ``name``.
    max_retries
        Retries after the first attempt for HTTP 429/5xx, timeouts and refused
        connections; ``max_retries + 1`` attempts in all.
    backoff_s
        Wait before the first retry; doubled for each further one (a
        ``Retry-After`` header, capped at 60 s, is honoured when longer).
    timeout_s
        Client-side timeout of each HTTP request, in seconds.

    Returns
    -------
    geopandas.GeoDataFrame
        Columns :data:`gotpr.osm.extract.FEATURE_COLUMNS`, EPSG:4326, sorted by type then id.

    Raises
    ------
    OverpassError
        Unreachable endpoint, retries exhausted, a ``remark`` answer (never
        cached, not retried: the same query would fail the same way), another
        HTTP error, or an unusable response.
    EmptyAreaError
        The area holds no matching features.
    """
    south, west, north, east = check_bbox(bbox, OverpassError)
    if max_retries < 0 or backoff_s < 0 or timeout_s <= 0:
        raise OverpassError("max_retries and backoff_s must be >= 0 and timeout_s > 0")
    url = _normalize_endpoint(endpoint)
    cache = Path(cache_dir)
    cache.mkdir(parents=True, exist_ok=True)
    tags: dict[str, bool | str | list[str]] = {key: True for key in sorted({*tag_keys, "name"})}

    with _LOCK:
        _purge_stale_tmp(cache)
        raw = _fetch_with_retries(
            (west, south, east, north), tags, url, cache, max_retries, backoff_s, timeout_s
        )
    frame = _to_features(raw)
    if frame.empty:
        raise EmptyAreaError(f"no OSM features in bbox {tuple(bbox)} from Overpass at {url}")
    return frame


def _purge_stale_tmp(cache_dir: Path) -> None:
    # temporary files survive only a killed process; they are never valid entries
    # (``.*.tmp``: the names older versions wrote)
    for path in cache_dir.glob(".*"):
        if path.is_file() and (locks.is_leftover_name(path.name) or path.name.endswith(".tmp")):
            path.unlink(missing_ok=True)


def _fetch_with_retries(
    ox_bbox: tuple[float, float, float, float],
    tags: dict[str, bool | str | list[str]],
    url: str,
    cache: Path,
    max_retries: int,
    backoff_s: float,
    timeout_s: float,
) -> gpd.GeoDataFrame:
    """Run osmnx's bbox query, retrying transient failures; map errors to gotpr's."""
    purged = False
    attempt = 0
    while True:
        try:
            with _osmnx_configured(url, cache, timeout_s):
                return ox.features.features_from_bbox(bbox=ox_bbox, tags=tags)
        except json.JSONDecodeError as exc:
            # a cache file osmnx cannot parse: drop unreadable entries once and refetch
            if purged:
                raise OverpassError(f"Overpass cache under {cache} is unreadable: {exc}") from exc
            removed = _purge_unreadable_cache(cache)
            log.warning("removed %d unreadable Overpass cache file(s) from %s", removed, cache)
            purged = True
            continue
        except _RemarkError as exc:
            raise OverpassError(
                f"Overpass at {url} answered with an error remark (not cached): {exc}"
            ) from exc
        except InsufficientResponseError as exc:
            if "No matching features" in str(exc):
                raise EmptyAreaError(
                    f"no OSM features in bbox {ox_bbox} (west, south, east, north) "
                    f"from Overpass at {url}"
                ) from exc
            raise OverpassError(f"Overpass at {url} gave an unusable response: {exc}") from exc
        except ResponseStatusCodeError as exc:
            raise OverpassError(f"Overpass at {url} answered with an error: {exc}") from exc
        except (_RetryableStatus, requests.Timeout, requests.ConnectionError) as exc:
            if attempt >= max_retries:
                raise _final_error(exc, url, attempt + 1) from exc
            wait = backoff_s * 2**attempt
            if isinstance(exc, _RetryableStatus) and exc.retry_after is not None:
                wait = max(wait, exc.retry_after)
            log.warning(
                "Overpass at %s failed (%s); retry %d/%d in %.1f s",
                url,
                _describe(exc),
                attempt + 1,
                max_retries,
                wait,
            )
            time.sleep(wait)
            attempt += 1


def _is_timeout(exc: BaseException) -> bool:
    # requests reports a read timeout in the middle of the body as a ConnectionError
    return isinstance(exc, requests.Timeout) or (
        isinstance(exc, requests.ConnectionError) and "timed out" in str(exc).lower()
    )


def _describe(exc: BaseException) -> str:
    if _is_timeout(exc):
        return f"timed out ({type(exc).__name__})"
    if isinstance(exc, requests.ConnectionError):
        return f"connection failed ({exc})"
    return str(exc)


def _final_error(exc: BaseException, url: str, attempts: int) -> OverpassError:
    if isinstance(exc, requests.ConnectionError) and not _is_timeout(exc):
        return OverpassError(
            f"Overpass at {url} is unreachable (offline, or the server refused the "
            f"connection) after {attempts} attempt(s): {exc}"
        )
    return OverpassError(f"Overpass at {url} failed after {attempts} attempt(s): {_describe(exc)}")


def _to_features(raw: gpd.GeoDataFrame) -> gpd.GeoDataFrame:
    """Convert osmnx's frame (index element/id, one column per tag) to the shared schema."""
    flat = raw.reset_index()
    # every column osmnx adds besides the index and geometry is an OSM tag
    tag_columns = [c for c in flat.columns if c not in ("element", "id", "geometry")]
    values = flat[tag_columns].to_numpy(dtype=object)
    present = pd.notna(values)
    tag_dicts = [
        {tag_columns[j]: str(row[j]) for j in np.flatnonzero(mask)}
        for row, mask in zip(values, present, strict=True)
    ]
    return features_frame(
        osm_type=flat["element"].astype(str).tolist(),
        osm_id=flat["id"].astype(np.int64).tolist(),
        name=[tags.get("name") or None for tags in tag_dicts],
        tags=[tags_json(tags) for tags in tag_dicts],
        geometry=flat.geometry.tolist(),
    )
