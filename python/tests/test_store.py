"""The store through the package: loads, queries, updates, exports, stats
and validation, and bad input raising the right exception with the store
left as it was."""

import threading

import pytest

import wasn
from conftest import need

EX = "http://example.org/home#"
WEIGHT = "https://w3id.org/wasn#weight"


def milk(milk_kb):
    store = wasn.Store.memory()
    report = store.load(milk_kb)
    assert report["after"] - report["before"] == report["quads"] == 120
    return store


def test_a_select_gives_python_values(milk_kb):
    store = milk(milk_kb)
    rows = store.query(
        f"SELECT ?o ?w WHERE {{ <{EX}Milk_1> ?p ?o {{| <{WEIGHT}> ?w |}} }} ORDER BY ?w"
    )
    assert [r["o"] for r in rows] == [EX + "Node_2", EX + "Cocoball_1", EX + "DiningTable_1"]
    assert all(isinstance(r["o"], wasn.IRI) for r in rows)
    assert [r["w"] for r in rows] == [0.7, 0.77, 0.8]
    assert all(type(r["w"]) is float for r in rows)


def test_ask_construct_and_triple_terms(milk_kb):
    store = milk(milk_kb)
    assert store.query(f"ASK {{ <{EX}Milk_1> ?p ?o }}") is True
    assert store.query("ASK { <http://example.org/nothing> ?p ?o }") is False
    triples = store.query(f"CONSTRUCT {{ <{EX}Milk_1> ?p ?o }} WHERE {{ <{EX}Milk_1> ?p ?o }}")
    assert triples and all(len(t) == 3 and t[0] == EX + "Milk_1" for t in triples)
    reified = store.query(
        f"SELECT ?t WHERE {{ ?r rdf:reifies ?t . FILTER(SUBJECT(?t) = <{EX}Milk_1> && OBJECT(?t) = <{EX}Node_2>) }}"
    )
    t = reified[0]["t"]
    assert isinstance(t, tuple) and t == (EX + "Milk_1", t[1], EX + "Node_2")
    assert all(isinstance(x, wasn.IRI) for x in t)
    typed = store.query('SELECT ?a ?b ?c ?d WHERE { BIND(3 AS ?a) BIND(true AS ?b) BIND("x"@en AS ?c) BIND(NOW() AS ?d) }')
    row = typed[0]
    assert row["a"] == 3 and type(row["a"]) is int
    assert row["b"] is True
    assert isinstance(row["c"], wasn.Literal) and row["c"].language == "en"
    assert isinstance(row["d"], wasn.Literal) and row["d"].datatype.endswith("#dateTime")
    # An unbound variable is left out of its row.
    assert store.query("SELECT ?x ?y WHERE { BIND(1 AS ?x) }") == [{"x": 1}]


def test_a_bad_load_names_file_line_and_column_and_changes_nothing(milk_kb, tmp_path):
    store = milk(milk_kb)
    before = store.export("nquads")
    bad = tmp_path / "bad.ttl"
    bad.write_text("@prefix ex: <http://example.org/home#> .\nex:a ex:b ex:c .\nex:d ex:e ex:f ex:g .\n")
    with pytest.raises(wasn.LoadError) as e:
        store.load(bad)
    assert e.value.path == str(bad)
    assert e.value.line == 3
    assert e.value.column is not None
    assert str(bad) in str(e.value)
    # Text names itself "<text>", and a weight out of [0,1] is refused too.
    with pytest.raises(wasn.LoadError) as e:
        store.load(
            "@prefix ex: <http://example.org/home#> . @prefix wasn: <https://w3id.org/wasn#> .\n"
            "ex:a ex:b ex:c {| wasn:weight 1.5 |} ."
        )
    assert e.value.path == "<text>"
    assert "weight" in str(e.value)
    assert store.export("nquads") == before
    with pytest.raises(wasn.LoadError):
        store.load(tmp_path / "missing.ttl", format="turtle")
    assert isinstance(e.value, wasn.WasnError)


def test_updates_are_atomic_and_a_bad_one_changes_nothing(milk_kb):
    store = milk(milk_kb)
    n = len(store)
    store.update(f"INSERT DATA {{ <{EX}Milk_1> <{EX}colour> \"white\" }}")
    assert len(store) == n + 1
    before = store.export("nquads")
    with pytest.raises(wasn.QueryError) as e:
        store.update("INSERT DATA { oops }")
    assert "invalid SPARQL" in str(e.value)
    with pytest.raises(wasn.QueryError):
        store.query("SELECT WHERE")
    assert store.export("nquads") == before


def test_export_profiles_and_rdflib_keep_every_weight(milk_kb):
    rdflib = need("rdflib")
    store = milk(milk_kb)
    # The knowledge base's weights (the ontology's graph aside).
    weights = store.export("nquads").count(f"<{WEIGHT}>")
    assert weights == 22
    for fmt in ("turtle", "trig", "nquads", "ntriples"):
        assert EX + "Milk_1" in store.export(fmt)
    assert "Statement" in store.export("turtle", "reification")
    with pytest.raises(wasn.WasnError):
        store.export("turtle", "no-such-profile")
    dataset = store.to_rdflib()
    w = rdflib.URIRef(WEIGHT)
    assert len(list(dataset.triples((None, w, None)))) == weights
    # Back through the same profile: the same weighted graph.
    again = wasn.Store.memory()
    again.load(dataset.serialize(format="turtle"), profile="reification")
    assert again.export("nquads").count(f"<{WEIGHT}>") == weights
    weighted = f"SELECT ?s ?p ?o ?w WHERE {{ ?s ?p ?o {{| <{WEIGHT}> ?w |}} }} ORDER BY ?s ?p ?o"
    assert again.query(weighted) == store.query(weighted)


def test_every_export_profile_loads_back_as_text(milk_kb):
    store = milk(milk_kb)
    weighted = f"SELECT ?s ?p ?o ?w WHERE {{ ?s ?p ?o {{| <{WEIGHT}> ?w |}} }} ORDER BY ?s ?p ?o ?w"
    for profile in ("rdf12", "rdf-star", "owl", "reification", "jsonld", "jsonld-owl"):
        again = wasn.Store.memory()
        again.load(store.export("turtle", profile), profile=profile)
        assert again.query(weighted) == store.query(weighted), profile


def test_stats_and_validate(milk_kb):
    store = milk(milk_kb)
    stats = store.stats()
    assert stats["quads"] == len(store)
    assert sum(stats["weight_histogram"]) == 22
    assert store.validate() == []
    store.update(f"INSERT DATA {{ <{EX}Milk_1> <https://w3id.org/wasn/omrkf#hasAction> <{EX}Milk_1> }}")
    problems = store.validate()
    assert [p["shape"] for p in problems] == ["wasn:HasActionShape"], problems
    assert problems[0]["severity"] == "error"


def test_an_on_disk_store_is_held_by_one_owner(tmp_path, milk_kb):
    path = tmp_path / "store"
    store = wasn.Store(path)
    store.load(milk_kb)
    with pytest.raises(wasn.WasnError) as e:
        wasn.Store(path)
    assert "in use by another process" in str(e.value)
    n = len(store)
    del store
    import gc

    gc.collect()
    assert len(wasn.Store(path)) == n


def test_two_threads_query_one_store(milk_kb):
    store = milk(milk_kb)
    expected = store.query(f"SELECT ?p ?o WHERE {{ <{EX}Milk_1> ?p ?o }} ORDER BY ?p ?o")
    results, errors = [], []

    def work():
        try:
            for _ in range(50):
                results.append(store.query(f"SELECT ?p ?o WHERE {{ <{EX}Milk_1> ?p ?o }} ORDER BY ?p ?o"))
        except Exception as e:  # noqa: BLE001 - the assertion below reports it
            errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert len(results) == 100 and all(r == expected for r in results)
