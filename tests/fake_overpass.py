"""A fake Overpass API: a real HTTP server on 127.0.0.1 serving data from an OSM extract.

It answers ``/api/interpreter`` (POST form field or GET parameter ``data``) the
way Overpass answers the queries osmnx builds: for each ``node|way|relation``
statement with a ``['key']`` filter and a ``(poly:'lat lon ...')`` area, the
elements with that key inside the polygon, plus (``(._;>;)``) their member ways
and nodes, as Overpass JSON. ``/api/status`` answers like a server with free
slots.

Faults are queued and consumed one per interpreter request, so a test can
script "429, then success":

* an int (``429``, ``504``): that HTTP status with a short HTML body;
* ``"timeout"``: hold the request ``hang_s`` seconds (longer than the client
  timeout), then try to answer normally;
* ``"remark"``: HTTP 200 with no elements and an Overpass runtime-error remark;
* ``"garbage"``: HTTP 200 with a body that is not JSON.

Every sleep waits on the stop event, so :meth:`FakeOverpass.stop` returns
promptly even while a request hangs.
"""

from __future__ import annotations

import json
import re
import threading
from collections import deque
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import numpy as np
import osmium
import shapely
from shapely.geometry import LineString, Polygon

REMARK = 'runtime error: Query timed out in "query" at line 1 after 180 seconds.'

_STATEMENT = re.compile(
    r"\((node|way|relation)\[(['\"])(?P<key>.+?)\2\]\(poly:(['\"])(?P<poly>[-0-9. ]+)\4\)"
)
_MEMBER_TYPES = {"n": "node", "w": "way", "r": "relation"}


class OsmStore:
    """An extract held as Overpass JSON elements, with geometry for area queries."""

    def __init__(self, path: str | Path) -> None:
        self.nodes: dict[int, dict] = {}
        self.ways: dict[int, dict] = {}
        self.relations: dict[int, dict] = {}
        for obj in osmium.FileProcessor(str(path)):
            tags = {tag.k: tag.v for tag in obj.tags}
            if isinstance(obj, osmium.osm.Node):
                if not obj.location.valid():
                    continue
                element = {
                    "type": "node",
                    "id": obj.id,
                    "lat": obj.location.lat,
                    "lon": obj.location.lon,
                }
                target = self.nodes
            elif isinstance(obj, osmium.osm.Way):
                element = {"type": "way", "id": obj.id, "nodes": [n.ref for n in obj.nodes]}
                target = self.ways
            else:
                members = [
                    {"type": _MEMBER_TYPES[m.type], "ref": m.ref, "role": m.role}
                    for m in obj.members
                ]
                element = {"type": "relation", "id": obj.id, "members": members}
                target = self.relations
            if tags:
                element["tags"] = tags
            target[obj.id] = element
        self._node_ids = np.fromiter(self.nodes, dtype=np.int64)
        self._node_xy = np.array([(n["lon"], n["lat"]) for n in self.nodes.values()]).reshape(-1, 2)
        self._way_lines = {wid: self._way_line(way) for wid, way in self.ways.items()}

    def _way_line(self, way: dict):
        coords = [
            (self.nodes[r]["lon"], self.nodes[r]["lat"]) for r in way["nodes"] if r in self.nodes
        ]
        if len(coords) >= 2:
            return LineString(coords)
        return shapely.points(coords[0]) if coords else None

    def _nodes_in(self, polygon: Polygon) -> set[int]:
        if not len(self._node_ids):
            return set()
        inside = shapely.contains_xy(polygon, self._node_xy[:, 0], self._node_xy[:, 1])
        return set(self._node_ids[inside].tolist())

    def query(self, query: str) -> list[dict]:
        """Elements answering an osmnx features query (statements it cannot read are ignored)."""
        found: dict[str, set[int]] = {"node": set(), "way": set(), "relation": set()}
        areas: dict[str, tuple[Polygon, set[int], set[int]]] = {}
        for match in _STATEMENT.finditer(query):
            kind, key, poly = match.group(1), match.group("key"), match.group("poly")
            if poly not in areas:
                numbers = [float(v) for v in poly.split()]
                polygon = Polygon(list(zip(numbers[1::2], numbers[0::2], strict=True)))
                shapely.prepare(polygon)
                ways_in = {
                    wid
                    for wid, line in self._way_lines.items()
                    if line is not None and polygon.intersects(line)
                }
                areas[poly] = (polygon, self._nodes_in(polygon), ways_in)
            _, nodes_in, ways_in = areas[poly]
            if kind == "node":
                found["node"] |= {i for i in nodes_in if key in self.nodes[i].get("tags", {})}
            elif kind == "way":
                found["way"] |= {i for i in ways_in if key in self.ways[i].get("tags", {})}
            else:
                for rid, rel in self.relations.items():
                    if key in rel.get("tags", {}) and any(
                        (m["type"] == "way" and m["ref"] in ways_in)
                        or (m["type"] == "node" and m["ref"] in nodes_in)
                        for m in rel["members"]
                    ):
                        found["relation"].add(rid)
        self._recurse_down(found)
        return (
            [self.nodes[i] for i in sorted(found["node"])]
            + [self.ways[i] for i in sorted(found["way"])]
            + [self.relations[i] for i in sorted(found["relation"])]
        )

    def _recurse_down(self, found: dict[str, set[int]]) -> None:
        """Overpass ``>``: relations' member ways and nodes, then all ways' nodes."""
        for rid in found["relation"]:
            for m in self.relations[rid]["members"]:
                if m["type"] == "way" and m["ref"] in self.ways:
                    found["way"].add(m["ref"])
                elif m["type"] == "node" and m["ref"] in self.nodes:
                    found["node"].add(m["ref"])
        for wid in found["way"]:
            found["node"].update(r for r in self.ways[wid]["nodes"] if r in self.nodes)


class FakeOverpass:
    """Threaded HTTP server imitating Overpass; use as a context manager or start/stop.

    Parameters
    ----------
    extract
        OSM extract whose elements the server answers from, or an :class:`OsmStore`
        already loaded (so that many short-lived servers share one parse).
    hang_s
        How long a ``"timeout"`` fault holds the request.
    """

    def __init__(self, extract: str | Path | OsmStore, *, hang_s: float = 2.0) -> None:
        self.store = extract if isinstance(extract, OsmStore) else OsmStore(extract)
        self.hang_s = hang_s
        self.faults: deque[int | str] = deque()
        self.queries: list[str] = []
        self.status_requests = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._server = ThreadingHTTPServer(("127.0.0.1", 0), self._handler_class())
        self._server.daemon_threads = True
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        """Base URL to pass as the Overpass endpoint."""
        host, port = self._server.server_address[:2]
        return f"http://{host}:{port}/api"

    @property
    def requests(self) -> int:
        """Number of interpreter requests received so far."""
        with self._lock:
            return len(self.queries)

    def push(self, *faults: int | str) -> None:
        """Queue faults for the next interpreter requests, in order."""
        with self._lock:
            self.faults.extend(faults)

    def start(self) -> FakeOverpass:
        self._thread = threading.Thread(
            target=self._server.serve_forever, daemon=True, kwargs={"poll_interval": 0.05}
        )
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._server.shutdown()
        self._server.server_close()
        if self._thread is not None:
            self._thread.join(timeout=5)

    def __enter__(self) -> FakeOverpass:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def _next_fault(self, query: str) -> int | str | None:
        with self._lock:
            self.queries.append(query)
            return self.faults.popleft() if self.faults else None

    def _handler_class(self):
        fake = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *args) -> None:  # keep pytest output clean
                pass

            def do_GET(self) -> None:
                parsed = urlparse(self.path)
                if parsed.path.endswith("/status"):
                    with fake._lock:
                        fake.status_requests += 1
                    self._send(200, _status_text(), "text/plain")
                elif parsed.path.endswith("/interpreter"):
                    self._interpret(parse_qs(parsed.query).get("data", [""])[0])
                else:
                    self._send(404, b"not found", "text/plain")

            def do_POST(self) -> None:
                length = int(self.headers.get("Content-Length", 0))
                body = self.rfile.read(length).decode("utf-8")
                if not urlparse(self.path).path.endswith("/interpreter"):
                    self._send(404, b"not found", "text/plain")
                    return
                self._interpret(parse_qs(body).get("data", [""])[0])

            def _interpret(self, query: str) -> None:
                fault = fake._next_fault(query)
                if isinstance(fault, int):
                    html = f"<html><body>fake error {fault}</body></html>".encode()
                    self._send(fault, html, "text/html")
                    return
                if fault == "timeout" and fake._stop.wait(fake.hang_s):
                    return  # server stopping: drop the request
                if fault == "garbage":
                    self._send(200, b"<html>not json</html>", "text/html")
                    return
                payload = {
                    "version": 0.6,
                    "generator": "gotpr fake Overpass",
                    "osm3s": {"timestamp_osm_base": "2024-01-01T00:00:00Z"},
                    "elements": [] if fault == "remark" else fake.store.query(query),
                }
                if fault == "remark":
                    payload["remark"] = REMARK
                self._send(200, json.dumps(payload).encode(), "application/json")

            def _send(self, status: int, body: bytes, content_type: str) -> None:
                try:
                    self.send_response(status)
                    self.send_header("Content-Type", content_type)
                    self.send_header("Content-Length", str(len(body)))
                    self.end_headers()
                    self.wfile.write(body)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up (timeout fault)

        return Handler


def _status_text() -> bytes:
    # osmnx reads the fifth line's first token as the number of free slots
    return (
        b"Connected as: 1\n"
        b"Current time: 2024-01-01T00:00:00Z\n"
        b"Announced endpoint: none\n"
        b"Rate limit: 2\n"
        b"2 slots available now.\n"
        b"Currently running queries (pid, space limit, time limit, start time):\n"
    )
