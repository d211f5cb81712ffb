"""wasn: weighted action-coupled semantic networks in RDF 1.2.

A service robot's knowledge base as RDF 1.2 with weighted reifiers, and an
engine that recommends the next action (``goto``, ``lookAround``,
``recognizeObject``) by spreading activation over a working-memory
subgraph, learning from each outcome. This package is the library of the
``wasn`` command line: the same store, the same sessions, the same JSON
protocol (``docs/protocol.schema.json``), embedded in the process or, with
:class:`Client`, against ``wasn serve``.

>>> import wasn
>>> store = wasn.Store.memory()
>>> store.load("examples/milk/kb.ttl")            # doctest: +SKIP
>>> session = store.session(prefixes={"ex": "http://example.org/home#"})
>>> step = session.goal("ex:Milk_1", at="ex:Node_1", objects=["ex:Waffle_1"])  # doctest: +SKIP
>>> step.recommendation.action                     # doctest: +SKIP
'https://w3id.org/wasn/omrkf#goto'
"""

from __future__ import annotations

import json
import os
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

from . import _wasn
from ._wasn import LoadError, QueryError, SessionError, WasnError

__all__ = [
    "Store",
    "Session",
    "Client",
    "Step",
    "Recommendation",
    "Explanation",
    "Activation",
    "Grounding",
    "Picture",
    "Pictures",
    "IRI",
    "BlankNode",
    "Literal",
    "Triple",
    "WasnError",
    "LoadError",
    "QueryError",
    "SessionError",
]

XSD = "http://www.w3.org/2001/XMLSchema#"
RDF_LANG_STRING = "http://www.w3.org/1999/02/22-rdf-syntax-ns#langString"


class IRI(str):
    """An IRI: a ``str`` (its value) that is not a literal."""

    __slots__ = ()

    def __repr__(self) -> str:
        return f"IRI({str.__repr__(self)})"


class BlankNode(str):
    """A blank node: a ``str`` (its label)."""

    __slots__ = ()

    def __repr__(self) -> str:
        return f"BlankNode({str.__repr__(self)})"


class Literal(str):
    """A literal of no Python type of its own (a date, a language-tagged
    string): its lexical form, with ``datatype`` and ``language``."""

    __slots__ = ("datatype", "language")

    def __new__(cls, value: str, datatype: str, language: Optional[str] = None) -> "Literal":
        obj = super().__new__(cls, value)
        obj.datatype = datatype
        obj.language = language
        return obj

    def __repr__(self) -> str:
        tag = f"@{self.language}" if self.language else f"^^<{self.datatype}>"
        return f"Literal({str.__repr__(self)}{tag})"


Term = Union[IRI, BlankNode, Literal, str, int, float, bool, "Triple"]
Triple = Tuple[Any, Any, Any]

_INTEGERS = {
    "integer", "int", "long", "short", "byte", "nonNegativeInteger", "positiveInteger",
    "negativeInteger", "nonPositiveInteger", "unsignedLong", "unsignedInt",
    "unsignedShort", "unsignedByte",
}


def _term(t: Any) -> Any:
    """A term of the native layer as a Python value: IRIs, blank nodes,
    literals as ``str``/``int``/``float``/``bool`` where XSD says so, triple
    terms as tuples."""
    if t is None:
        return None
    kind = t[0]
    if kind == "iri":
        return IRI(t[1])
    if kind == "bnode":
        return BlankNode(t[1])
    if kind == "triple":
        return (_term(t[1]), _term(t[2]), _term(t[3]))
    _, value, datatype, language = t
    if language is not None or datatype == RDF_LANG_STRING:
        return Literal(value, datatype, language)
    if datatype.startswith(XSD):
        local = datatype[len(XSD):]
        try:
            if local == "string":
                return value
            if local == "boolean":
                return value in ("true", "1")
            if local in _INTEGERS:
                return int(value)
            if local in ("decimal", "double", "float"):
                return float(value)
        except ValueError:
            pass
    return Literal(value, datatype)


def _is_path(source: Any) -> bool:
    """A ``str`` is a path when it names an existing file; text has no
    such name (or a newline)."""
    return isinstance(source, str) and "\n" not in source and os.path.isfile(source)


class Store:
    """A wASN store: RocksDB at ``path``, or in memory (:meth:`memory`).

    One process holds an on-disk store at a time. Its calls release the
    GIL, so threads query one store in parallel (a session's cycle, under
    a millisecond, holds it).
    """

    def __init__(self, path: Union[str, "os.PathLike[str]"], robot: Optional[str] = None):
        self._native = _wasn.Store(os.fspath(path), robot)

    @classmethod
    def memory(cls, robot: Optional[str] = None) -> "Store":
        """A throw-away store in memory."""
        store = cls.__new__(cls)
        store._native = _wasn.Store.memory(robot)
        return store

    def load(
        self,
        source: Union[str, "os.PathLike[str]"],
        format: Optional[str] = None,
        profile: str = "rdf12",
    ) -> Dict[str, int]:
        """Loads a file (a path) or RDF text in one transaction: all of it
        or nothing. ``format``: turtle, trig, ntriples, nquads or rdfxml;
        for a file, by default, from its extension. ``profile``: how the
        input carries weights (rdf12, rdf-star, owl, reification, jsonld,
        jsonld-owl), as :meth:`export` writes them. A refused load raises
        :class:`LoadError` (with ``path``, ``line`` and ``column``) and
        leaves the store as it was."""
        if isinstance(source, os.PathLike) or _is_path(source):
            quads, before, after = self._native.load_file(os.fspath(source), format, profile)
        else:
            quads, before, after = self._native.load_text(str(source), format, "<text>", profile)
        return {"quads": quads, "before": before, "after": after}

    def query(self, sparql: str, union: bool = False) -> Union[List[Dict[str, Any]], bool, List[Triple]]:
        """Runs a SPARQL 1.2 query: a SELECT gives a list of rows (``dict``
        of variable to value, unbound variables left out), an ASK a
        ``bool``, a CONSTRUCT or DESCRIBE a list of triples. ``union``
        queries every graph, episodes included."""
        answer = self._native.query(sparql, union)
        if answer[0] == "boolean":
            return answer[1]
        if answer[0] == "triples":
            return [tuple(_term(x) for x in t) for t in answer[1]]
        _, variables, rows = answer
        return [
            {v: _term(x) for v, x in zip(variables, row) if x is not None}
            for row in rows
        ]

    def update(self, sparql: str) -> None:
        """Runs a SPARQL 1.2 update atomically; a refused one changes
        nothing."""
        self._native.update(sparql)

    def export(self, format: str = "turtle", profile: str = "rdf12") -> str:
        """The knowledge base as text (``wasn export``): ``format`` turtle,
        trig, nquads or ntriples; ``profile`` rdf12, rdf-star, owl,
        reification, jsonld or jsonld-owl."""
        return self._native.export(format, profile)

    def stats(self) -> Dict[str, Any]:
        """``wasn stats --json``: quads, classes, predicates, weights."""
        return json.loads(self._native.stats_json())

    def validate(self) -> List[Dict[str, Any]]:
        """The problems ``wasn validate`` reports: each with ``severity``
        (error or warning), ``shape``, ``message`` and ``triple``."""
        return json.loads(self._native.validate_json())

    def __len__(self) -> int:
        return len(self._native)

    def session(
        self,
        policy: Optional[str] = None,
        config: Optional[Mapping[str, Any]] = None,
        prefixes: Optional[Mapping[str, str]] = None,
        persist: bool = True,
    ) -> "Session":
        """A session on this store: ``policy`` "robot" (the default) or
        "paper"; ``config`` the engine's settings (as ``--config`` takes
        them); ``prefixes`` names requests may use; ``persist`` writes the
        episodes and what they teach."""
        settings = dict(config or {})
        if policy is not None:
            settings["policy"] = policy
        text = json.dumps(settings) if settings else None
        native = self._native.session(text, list((prefixes or {}).items()), persist)
        return Session(_Embedded(native, self, text))

    def explain(self, episode: str, config: Optional[Mapping[str, Any]] = None) -> "Pictures":
        """The pictures of a stored episode's BoP, step by step (``wasn
        explain``), replayed from its request log under ``config``;
        nothing is written."""
        svgs, html, notes = self._native.explain(episode, json.dumps(dict(config)) if config else None)
        return Pictures([Picture(s) for s in svgs], html, notes)

    def to_rdflib(self):
        """The knowledge base as an ``rdflib.Dataset``, through the
        ``reification`` profile (``rdf:Statement``s), so that every weight
        survives in a library without RDF 1.2. :meth:`load` with
        ``profile="reification"`` takes it back."""
        import rdflib

        dataset = rdflib.Dataset()
        dataset.parse(data=self.export("turtle", "reification"), format="turtle")
        return dataset


@dataclass(frozen=True)
class Activation:
    """A node and its activation (eq. 9)."""

    node: str
    activation: float


@dataclass(frozen=True)
class Grounding:
    """How an input was matched (eq. 7): ``matched`` is none for an input
    that matched nothing, ``via`` says how."""

    input: Any
    matched: Optional[str]
    sim: Optional[float]
    via: Optional[str]
    growth: Optional[int]
    json: Dict[str, Any] = field(repr=False, compare=False)


@dataclass(frozen=True)
class Recommendation:
    """The next action: ``action`` an action IRI, ``target`` its target,
    ``epistemic`` whether it only gathers knowledge."""

    action: str
    target: str
    epistemic: bool


@dataclass(frozen=True)
class Explanation:
    """Why: the reason in words, the strongest activations, how the
    inputs were grounded, the dummy nodes; ``json`` holds every field the
    protocol sends."""

    reason: str
    top_activations: List[Activation]
    grounding: List[Grounding]
    dummies: List[Dict[str, Any]]
    json: Dict[str, Any] = field(repr=False, compare=False)


class Step:
    """A session's response: ``status`` (searching, goal_reached, gave_up,
    idle, …), the episode, the recommendation and its explanation when
    there is one; ``json`` is the response as the JSON protocol sends it.
    An embedded session's response stays in Rust until a field is asked
    for; the JSON is written only when ``json`` or ``explanation`` is."""

    __slots__ = ("_reply", "_json", "_recommendation", "_explanation")

    def __init__(self, response: Any):
        # A `dict` of the protocol's JSON (a server's), or the native reply.
        self._reply = None if isinstance(response, dict) else response
        self._json = response if isinstance(response, dict) else None
        self._recommendation: Any = _UNSET
        self._explanation: Any = _UNSET

    @classmethod
    def from_json(cls, response: Dict[str, Any]) -> "Step":
        return cls(response)

    @property
    def json(self) -> Dict[str, Any]:
        if self._json is None:
            self._json = json.loads(self._reply.json())
        return self._json

    @property
    def status(self) -> str:
        return self._reply.status if self._reply is not None else self._json["status"]

    @property
    def episode(self) -> Optional[str]:
        return self._reply.episode if self._reply is not None else self._json.get("episode")

    @property
    def recommendation(self) -> Optional[Recommendation]:
        if self._recommendation is _UNSET:
            if self._reply is not None:
                rec = self._reply.recommendation
                self._recommendation = Recommendation(*rec) if rec else None
            else:
                rec = self._json.get("recommendation")
                self._recommendation = Recommendation(rec["action"], rec["target"], rec["epistemic"]) if rec else None
        return self._recommendation

    @property
    def explanation(self) -> Optional[Explanation]:
        if self._explanation is _UNSET:
            exp = self.json.get("explanation")
            self._explanation = None if exp is None else Explanation(
                reason=exp.get("reason", ""),
                top_activations=[Activation(a["node"], a["activation"]) for a in exp.get("top_activations", [])],
                grounding=[
                    Grounding(g.get("input"), g.get("matched"), g.get("sim"), g.get("via"), g.get("growth"), g)
                    for g in exp.get("grounding", [])
                ],
                dummies=list(exp.get("dummies", [])),
                json=exp,
            )
        return self._explanation

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Step) and other.json == self.json

    def __repr__(self) -> str:
        return f"Step(status={self.status!r}, recommendation={self.recommendation!r})"


_UNSET = object()


class Picture(str):
    """One step's BoP as SVG; Jupyter displays it."""

    __slots__ = ()

    def _repr_svg_(self) -> str:
        return str(self)


@dataclass(frozen=True)
class Pictures:
    """An episode's pictures: ``steps`` (one SVG each), ``html`` (the
    self-contained page with a slider), ``notes`` (where the replay
    differed from the record). Jupyter displays the page."""

    steps: List[Picture]
    html: str = field(repr=False)
    notes: List[str]

    def _repr_html_(self) -> str:
        return self.html

    def __len__(self) -> int:
        return len(self.steps)

    def __getitem__(self, i: int) -> Picture:
        return self.steps[i]


class _Embedded:
    """A session in this process."""

    def __init__(self, native: Any, store: Optional["Store"] = None, config: Optional[str] = None):
        self.native = native
        self.store = store
        self.config = config

    def handle(self, request: Dict[str, Any]) -> Any:
        return self.native.reply(json.dumps(request))


class Session:
    """One robot's session: a goal, observations, an outcome, as the JSON
    protocol has them (``docs/protocol.schema.json``). A refused request
    raises :class:`SessionError` with the protocol's message; the session
    goes on."""

    def __init__(self, transport: Any):
        self._transport = transport
        # A persisting session resumes its store's active episode.
        native = getattr(transport, "native", None)
        self.episode: Optional[str] = native.episode() if native is not None else None

    def request(self, request: Dict[str, Any]) -> Step:
        """Sends one request of the protocol as a ``dict``."""
        step = Step(self._transport.handle(request))
        if step.status == "error":
            error = step._reply.error if step._reply is not None else step.json.get("error")
            raise SessionError(error or "refused")
        if step.episode:
            self.episode = step.episode
        return step

    def explain(self) -> "Pictures":
        """The pictures of this session's episode so far (or its last),
        one per step; ``pictures[i]`` displays as SVG in Jupyter. Needs a
        session that persists its episodes."""
        store = getattr(self._transport, "store", None)
        if store is None:
            raise WasnError("explain() needs an embedded session (for a server: wasn explain on its store)")
        if self.episode is None:
            raise SessionError("no episode yet: send a goal first")
        config = json.loads(self._transport.config) if self._transport.config else None
        return store.explain(self.episode, config)

    def goal(
        self,
        target: str,
        at: Optional[str] = None,
        objects: Sequence[str] = (),
        features: Sequence[Iterable[str]] = (),
        action: Optional[str] = None,
        detections: Sequence[Mapping[str, Any]] = (),
    ) -> Step:
        """Starts an episode for ``target`` (``action`` by default
        findObject), the robot at ``at`` seeing ``objects``, feature
        sets ``features`` and a detector's ``detections`` (dicts as the
        protocol's: ``{"hypotheses": [{"class": ..., "score": ...}]}``)."""
        return self.request(
            _observation({"op": "goal", "target": target}, at, objects, features, action, detections)
        )

    def observe(
        self,
        at: Optional[str] = None,
        objects: Sequence[str] = (),
        features: Sequence[Iterable[str]] = (),
        detections: Sequence[Mapping[str, Any]] = (),
    ) -> Step:
        """One observation after carrying out the last recommendation."""
        return self.request(_observation({"op": "observe"}, at, objects, features, None, detections))

    def outcome(self, success: bool) -> Step:
        """Ends the episode; the store learns from it (eq. 12)."""
        return self.request({"op": "outcome", "success": bool(success)})

    def status(self) -> Step:
        """Where the session stands."""
        return self.request({"op": "status"})


def _observation(
    request: Dict[str, Any],
    at: Optional[str],
    objects: Sequence[str],
    features: Sequence[Iterable[str]],
    action: Optional[str],
    detections: Sequence[Mapping[str, Any]] = (),
) -> Dict[str, Any]:
    if detections:
        request["detections"] = [dict(d) for d in detections]
    if at is not None:
        request["at"] = at
    if action is not None:
        request["action"] = action
    if objects:
        request["objects"] = list(objects)
    if features:
        request["features"] = [list(f) for f in features]
    return request


class _Http:
    """A session of ``wasn serve``: the goal opens it (``POST /sessions``),
    observations and the outcome go to its own routes, the status is a
    ``GET`` (``docs/serve.md``)."""

    def __init__(self, client: "Client"):
        self.client = client
        self.id: Optional[str] = None
        self.searching = False

    def handle(self, request: Dict[str, Any]) -> Dict[str, Any]:
        op = request.get("op")
        if op == "goal":
            if self.searching:
                # As an embedded session does: one episode at a time.
                return {"status": "error", "error": "an episode is active: send its outcome first"}
            answer = self.client._send("POST", "/sessions", request)
            if "session_id" in answer:
                self.id = answer["session_id"]
            self.searching = answer.get("status") not in ("finished", "idle", "error", None)
            return answer
        if self.id is None:
            return {"status": "idle"} if op == "status" else {
                "status": "error",
                "error": f"no episode: send a goal before {op!r}",
            }
        path = f"/sessions/{self.id}"
        if op == "status":
            return self.client._send("GET", path, None)
        answer = self.client._send("POST", f"{path}/{op}", request)
        if answer.get("status") != "error":
            self.searching = answer.get("status") not in ("finished", "idle", None)
        return answer


class Client:
    """``wasn serve`` at ``url``: the same :meth:`session` and
    :meth:`query` as :class:`Store`, so a robot's code runs unchanged
    embedded or against a server. ``token`` is the server's bearer token
    (``--token-file``)."""

    def __init__(self, url: str, token: Optional[str] = None, timeout: float = 30.0):
        self.url = url.rstrip("/")
        self.token = token
        self.timeout = timeout

    def _request(self, method: str, path: str, body: Optional[bytes], content_type: Optional[str], accept: str) -> Tuple[int, bytes]:
        req = urllib.request.Request(self.url + path, data=body, method=method)
        if content_type:
            req.add_header("Content-Type", content_type)
        req.add_header("Accept", accept)
        if self.token:
            req.add_header("Authorization", f"Bearer {self.token}")
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as r:
                return r.status, r.read()
        except urllib.error.HTTPError as e:
            return e.code, e.read()
        except urllib.error.URLError as e:
            raise WasnError(f"{self.url}{path}: {e.reason}") from None

    def _send(self, method: str, path: str, request: Optional[Dict[str, Any]]) -> Dict[str, Any]:
        body = json.dumps(request).encode() if request is not None else None
        status, text = self._request(method, path, body, "application/json" if body else None, "application/json")
        try:
            answer = json.loads(text)
        except ValueError:
            raise WasnError(f"{self.url}{path}: HTTP {status}: {text[:200]!r}") from None
        if status >= 400 and answer.get("status") != "error":
            answer = {"status": "error", "error": answer.get("error", f"HTTP {status}")}
        return answer

    def session(self) -> Session:
        """A session on the server; its goal opens it there."""
        return Session(_Http(self))

    def query(self, sparql: str) -> Union[List[Dict[str, Any]], bool, List[Triple]]:
        """A SPARQL query against the server's endpoint (``POST /query``),
        with the values as :meth:`Store.query` gives them (SELECT and
        ASK)."""
        status, body = self._request(
            "POST", "/query", sparql.encode(), "application/sparql-query", "application/sparql-results+json"
        )
        if status >= 400:
            raise QueryError(body.decode(errors="replace"))
        answer = json.loads(body)
        if "boolean" in answer:
            return answer["boolean"]
        variables = answer["head"]["vars"]
        return [
            {v: _json_term(row[v]) for v in variables if v in row}
            for row in answer["results"]["bindings"]
        ]


def _json_term(t: Dict[str, Any]) -> Any:
    """A SPARQL JSON results term as :func:`_term` gives it."""
    kind = t["type"]
    if kind == "uri":
        return _term(("iri", t["value"]))
    if kind == "bnode":
        return _term(("bnode", t["value"]))
    if kind == "triple":
        v = t["value"]
        return (_json_term(v["subject"]), _json_term(v["predicate"]), _json_term(v["object"]))
    language = t.get("xml:lang")
    datatype = t.get("datatype", RDF_LANG_STRING if language else XSD + "string")
    return _term(("literal", t["value"], datatype, language))
