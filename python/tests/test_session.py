"""Sessions through the package, embedded and against a real `wasn serve`:
the same answers as the command line, field by field, and refusals as
exceptions that leave the session going."""

import json
import subprocess

import pytest

import wasn

EX = "http://example.org/home#"


def scenario(root):
    path = root / "examples" / "milk" / "scenario.jsonl"
    return [json.loads(l) for l in path.read_text().splitlines() if l.strip() and not l.lstrip().startswith("//")]


def without_episode(response):
    """The response with its episode's IRI (which its dummies' IRIs
    extend) replaced, and a server's session id left out."""
    text = json.dumps({k: v for k, v in response.items() if k != "session_id"})
    if response.get("episode"):
        text = text.replace(response["episode"], "EPISODE")
    return json.loads(text)


@pytest.mark.parametrize("policy", ["robot", "paper"])
def test_the_milk_scenario_gives_the_answers_of_wasn_replay(root, milk_kb, wasn_bin, policy):
    out = subprocess.run(
        [wasn_bin, "--memory", "replay", "--json", "--policy", policy, "--load", str(milk_kb),
         str(root / "examples" / "milk" / "scenario.jsonl")],
        capture_output=True, text=True, check=True,
    )
    cli = [json.loads(l) for l in out.stdout.splitlines() if l.startswith("{")]
    store = wasn.Store.memory()
    store.load(milk_kb)
    session = store.session(policy=policy)
    steps = [session.request(r) for r in scenario(root)]
    assert len(steps) == len(cli) >= 4
    for step, line in zip(steps, cli):
        assert without_episode(step.json) == without_episode(line)
        line = without_episode(line)
        # The typed fields are the protocol's, one by one.
        assert step.status == line["status"]
        rec = line.get("recommendation")
        if rec is None:
            assert step.recommendation is None
        else:
            assert (step.recommendation.action, step.recommendation.target, step.recommendation.epistemic) == (
                rec["action"], rec["target"], rec["epistemic"])
        exp = line.get("explanation")
        if exp is not None:
            assert step.explanation.reason == exp["reason"]
            assert [(a.node, a.activation) for a in step.explanation.top_activations] == [
                (a["node"], a["activation"]) for a in exp["top_activations"]]
            assert [(g.input, g.matched, g.sim, g.via) for g in step.explanation.grounding] == [
                (g["input"], g.get("matched"), g.get("sim"), g.get("via")) for g in exp["grounding"]]
            assert without_episode({"episode": step.episode, "d": step.explanation.dummies})["d"] == exp["dummies"]
    # The paper's recommendations (Section V): to Node_2, then a check of
    # the coffee.
    first = [s.recommendation for s in steps[:2]]
    assert first[0].action.endswith("#goto") and first[0].target == EX + "Node_2"
    assert first[1].action.endswith("#recognizeObject") and first[1].target == EX + "Coffee_1"


def test_a_refused_request_raises_and_the_session_goes_on(milk_kb):
    store = wasn.Store.memory()
    store.load(milk_kb)
    session = store.session(prefixes={"ex": EX})
    with pytest.raises(wasn.SessionError) as e:
        session.observe(at="ex:Node_1")
    assert "goal" in str(e.value)
    with pytest.raises(wasn.SessionError) as e:
        session.goal("ex:NoSuchThing", at="ex:Node_1")
    assert "NoSuchThing" in str(e.value)
    step = session.goal("ex:Milk_1", at="ex:Node_1", objects=["ex:Waffle_1"])
    assert step.status == "searching" and step.recommendation.target == EX + "Node_2"
    assert session.status().status == "searching"
    done = session.outcome(True)
    assert done.status == "finished"
    with pytest.raises(wasn.WasnError):
        store.session(policy="optimistic")
    with pytest.raises(wasn.WasnError) as e:
        store.session(config={"learning_rate": 5})
    assert "learning_rate" in str(e.value)


def test_an_outcome_teaches_the_store(milk_kb, tmp_path):
    store = wasn.Store(tmp_path / "s")
    store.load(milk_kb)
    weight = f"SELECT ?w WHERE {{ <{EX}Milk_1> ?p <{EX}Node_2> {{| <https://w3id.org/wasn#weight> ?w |}} }}"
    before = store.query(weight)[0]["w"]
    session = store.session(prefixes={"ex": EX})
    session.goal("ex:Milk_1", at="ex:Node_1")
    session.observe(at="ex:Node_2", objects=["ex:Milk_1"])
    session.outcome(True)
    assert store.query(weight)[0]["w"] > before


class Server:
    """`wasn serve` on a loopback port of its own, stopped by the test."""

    def __init__(self, wasn_bin, store):
        self.process = subprocess.Popen(
            [wasn_bin, "--store", str(store), "serve", "--bind", "127.0.0.1:0", "--prefix", f"ex={EX}"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        line = self.process.stdout.readline().strip()
        if not line.startswith("listening on "):
            self.stop()
            pytest.fail(f"wasn serve did not start: {line!r} {self.process.stderr.read()}")
        self.url = line[len("listening on "):]

    def stop(self):
        self.process.terminate()
        self.process.wait(timeout=30)


def test_a_client_of_wasn_serve_runs_the_same_code(wasn_bin, milk_kb, tmp_path):
    store_dir = tmp_path / "served"
    subprocess.run([wasn_bin, "--store", str(store_dir), "load", str(milk_kb)], check=True, capture_output=True)
    embedded = wasn.Store.memory()
    embedded.load(milk_kb)

    def robot(source):
        """A robot's code, unchanged whatever it runs against."""
        session = source.session() if isinstance(source, wasn.Client) else source.session(prefixes={"ex": EX})
        first = session.goal("ex:Milk_1", at="ex:Node_1", objects=["ex:Waffle_1"])
        second = session.observe(at="ex:Node_1", objects=["ex:Coffee_1"])
        rows = source.query(f"SELECT ?o WHERE {{ <{EX}Milk_1> <https://w3id.org/wasn/omrkf#on> ?o }}")
        return first, second, rows

    server = Server(wasn_bin, store_dir)
    try:
        client = wasn.Client(server.url)
        remote = robot(client)
        local = robot(embedded)
        for a, b in zip(remote[:2], local[:2]):
            assert a.recommendation == b.recommendation
            assert a.explanation.reason == b.explanation.reason
        assert remote[2] == local[2] and remote[2]
        assert all(isinstance(r["o"], wasn.IRI) for r in remote[2])
        with pytest.raises(wasn.SessionError):
            client.session().observe(at="ex:Node_1")
        with pytest.raises(wasn.QueryError):
            client.query("SELECT WHERE")
    finally:
        server.stop()


def test_explain_draws_every_step_of_the_episode(milk_kb, root, tmp_path):
    store = wasn.Store(tmp_path / "s")
    store.load(milk_kb)
    session = store.session()
    requests = scenario(root)
    for r in requests:
        session.request(r)
    pictures = session.explain()
    assert len(pictures) == len(requests)
    for p in pictures.steps:
        assert p._repr_svg_().startswith("<svg") and p.endswith("</svg>")
    # Each step draws its own BoP: the first and the last differ.
    assert pictures[0] != pictures[len(pictures) - 1]
    assert "<html" in pictures._repr_html_()
    # The replay under the session's own settings gives the recorded
    # recommendations: nothing to note.
    assert pictures.notes == []
    with pytest.raises(wasn.SessionError):
        wasn.Store.memory().session().explain()


def test_a_detection_version_of_the_scenario_gives_the_same_recommendations(root, milk_kb):
    """A detector's classes with scores, through the package's keywords."""
    def recommendations(session, steps):
        return [(s.status, s.recommendation and (s.recommendation.action, s.recommendation.target)) for s in steps]

    named = wasn.Store.memory()
    named.load(milk_kb)
    session = named.session(policy="paper")
    by_name = recommendations(session, [session.request(r) for r in scenario(root)])

    detected = wasn.Store.memory()
    detected.load(milk_kb)
    detected.load(root / "examples" / "milk" / "classes.ttl")
    session = detected.session(policy="paper")

    def seen(cls, score):
        return {"hypotheses": [{"class": EX + cls, "score": score}]}

    steps = [
        session.goal(EX + "Milk_1", at=EX + "Node_1", detections=[seen("Waffle", 0.93)]),
        session.observe(at=EX + "Node_1", detections=[seen("Coffee", 0.81)]),
        session.observe(at=EX + "Node_1"),
        session.observe(at=EX + "Node_2", detections=[seen("Cereal", 0.9)]),
        session.observe(at=EX + "Node_2", detections=[seen("Milk", 0.88), seen("Cereal", 0.91)]),
        session.outcome(True),
    ]
    assert recommendations(session, steps) == by_name
    assert steps[1].recommendation.target == EX + "Coffee_1"
    assert steps[4].status == "goal_reached"
    # A bad score names its field.
    session = detected.session(policy="paper")
    session.goal(EX + "Milk_1", at=EX + "Node_1")
    with pytest.raises(wasn.SessionError, match=r"detections\[0\]\.hypotheses\[0\]\.score"):
        session.observe(at=EX + "Node_1", detections=[seen("Milk", 1.5)])
