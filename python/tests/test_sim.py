"""`wasn.sim.Household`: Gymnasium's API on the task benchmark, with the
Rust benchmark's episodes, executor and costs."""

import json
import subprocess

import pytest

from conftest import need

gym = need("gymnasium")

import numpy as np  # noqa: E402

import wasn  # noqa: E402
from wasn.sim import ACTIONS, Household  # noqa: E402


@pytest.fixture(scope="module")
def bench(tmp_path_factory, wasn_bin):
    """`wasn bench tasks` on the households (quick grid, seed 1): its
    exported episodes and its per-episode results."""
    out = tmp_path_factory.mktemp("bench")
    subprocess.run(
        [wasn_bin, "bench", "tasks", "--memory", "--quick", "--household-only", "--seed", "1",
         "--agents", "dummy", "--export-worlds", str(out / "worlds"), "--out", str(out / "results")],
        check=True, capture_output=True,
    )
    results = json.loads((out / "results" / "results.json").read_text())["results"]
    return out, results


def exported(out, rooms, episode):
    cell = next((out / "worlds").glob(f"household-r{rooms}-*"))
    spec = json.loads((cell / f"episode-{episode:03}.json").read_text())
    truth = json.loads((cell / f"truth-{episode:03}.json").read_text())
    return spec, truth


@pytest.mark.parametrize("rooms", [40, 8])
def test_a_seed_gives_the_rust_benchmarks_episodes(bench, rooms):
    out, _ = bench
    env = Household(seed=1, rooms=rooms, episodes=200)
    for e in (0, 1, 57, 199):
        obs, info = env.reset(options={"episode": e})
        spec, truth = exported(out, rooms, e)
        assert info["target"].endswith(f"#object{spec['target']}")
        assert obs["at"] == spec["start"]
        assert env.truth() == [(o["furniture"], o["behind"]) for o in truth["objects"]]


def test_the_engine_on_the_env_scores_what_the_rust_benchmark_scored(bench):
    """The default engine (no learning) driven through the environment gets
    the benchmark's success and cost on every episode: the same executor,
    the same percepts, the same costs."""
    _, results = bench
    row = next(r for r in results if r["agent"] == "dummy" and r["cell"]["rooms"] == 40)
    env = Household(seed=1, rooms=40, episodes=200)
    store = wasn.Store.memory()
    store.load(env.knowledge_base())
    session = store.session(persist=False)
    for e in range(40):
        obs, info = env.reset(options={"episode": e})
        request = {"op": "goal", "target": info["target"], "at": info["at"], "objects": info["objects"],
                   "features": [{"elements": f} for f in info["features"]]}
        step = session.request(request)
        success, cost = False, 0.0
        while True:
            if step.status == "goal_reached":
                _, reward, terminated, _, info = env.step((ACTIONS.index("declare"), 0))
                success, cost = info["success"], info["cost"]
                break
            if step.status != "searching" or info.get("exhausted"):
                cost = env._counters()["cost"]
                break
            rec = step.recommendation
            _, _, _, truncated, info = env.step(env.action(rec.action, rec.target))
            step = session.request({"op": "observe", "at": info["at"], "objects": info["objects"],
                                    "features": [{"elements": f} for f in info["features"]]})
        session.request({"op": "outcome", "success": success})
        assert success == row["curve"][e], f"episode {e}"
        assert cost == pytest.approx(row["cost_curve"][e]), f"episode {e}"


def test_the_oracle_through_the_env_costs_the_benchmarks_reference():
    env = Household(seed=1, rooms=8, episodes=50)
    for e in range(50):
        obs, info = env.reset()
        assert info["episode"] == e
        # Where the target truly is: the node its furniture is seen from.
        furniture, behind = env.truth()[env._sim.resolve(info["target"])[1]]
        node = _node_of_furniture(env, furniture)
        if node != obs["at"]:
            obs, reward, *_ = env.step((ACTIONS.index("goto"), env.action("goto", env._sim.iri("node", node))[1]))
        if behind is not None:
            env.step((ACTIONS.index("lookAround"), env.action("lookAround", env._sim.iri("object", behind))[1]))
        _, reward, terminated, truncated, info = env.step((ACTIONS.index("declare"), 0))
        assert terminated and not truncated and info["success"] and reward == 1.0
        assert info["cost"] == env.oracle_cost(e)


_FURNITURE_NODES = {}


def _node_of_furniture(env, furniture):
    """The node a piece of furniture is seen from, read from the world's
    knowledge base (`near`)."""
    key = id(env)
    if key not in _FURNITURE_NODES:
        store = wasn.Store.memory()
        store.load(env.knowledge_base())
        rows = store.query(
            "SELECT ?f ?n WHERE { ?f a omrkf:Furniture ; omrkf:near ?n . ?n a omrkf:TopologicalNode }"
        )
        _FURNITURE_NODES[key] = {env._sim.resolve(r["f"])[1]: env._sim.resolve(r["n"])[1] for r in rows}
    return _FURNITURE_NODES[key][furniture]


def test_the_gymnasium_api():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("wasn/Household-v0", seed=3, rooms=6, episodes=20).unwrapped
    check_env(env, skip_render_check=False)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    again, _ = env.reset(seed=3)
    assert again["at"] == obs["at"] and (again["objects"] == obs["objects"]).all()
    assert "episode 3, step 0/30" in env.render()  # seed 3 starts at episode 3
    # Every step spends budget; the episode is truncated at the budget.
    truncated = False
    for _ in range(env.budget):
        obs, reward, terminated, truncated, info = env.step((ACTIONS.index("localize"), 0))
        assert reward < 0 and not terminated
    assert truncated and info["steps"] == env.budget
    with pytest.raises(RuntimeError):
        env.step((0, 0))
    env.reset()
    with pytest.raises(ValueError):
        env.step((-1, 0))
    with pytest.raises(ValueError):
        env.step((0, env.no_entity + 1))
    with pytest.raises(ValueError):
        env.action("fly", None)
    # A target the world has no name for (a dummy) is no entity, in the
    # space; recognising it without a report is refused as the benchmark's
    # executor refuses it.
    kind, entity = env.action("recognizeObject", "urn:wasn:episode:x/dummy/1")
    assert entity == env.no_entity and env.action_space.contains((np.int64(kind), np.int64(entity)))
    with pytest.raises(ValueError):
        Household(seed=1, rooms=0)


def test_the_pouct_peer_plans_on_the_benchmarks_executor(root, tmp_path):
    """benches/pomdp_search.py acts through wasn.sim: its summary row
    counts the episodes it ran and every one ends (found, wrong, or the
    budget)."""
    need("pomdp_py")
    import sys

    out = subprocess.run(
        [sys.executable, str(root / "benches" / "pomdp_search.py"), "--household", "8", "--seed", "1",
         "--episodes", "3", "--per-episode", str(tmp_path / "episodes.csv")],
        capture_output=True, text=True, check=True,
    )
    header, row = out.stdout.strip().splitlines()[-2:]
    fields = dict(zip(header.split(","), row.split(",")))
    assert fields["agent"] == "pouct" and fields["episodes"] == "3" and fields["rooms"] == "8"
    ends = [line.split(",")[1] for line in (tmp_path / "episodes.csv").read_text().splitlines()[1:]]
    assert len(ends) == 3 and set(ends) <= {"success", "wrong_declaration", "budget"}
    # The oracle costs are the environment's.
    env = Household(seed=1, rooms=8, episodes=200)
    oracle = [float(line.split(",")[6]) for line in (tmp_path / "episodes.csv").read_text().splitlines()[1:]]
    assert oracle == [env.oracle_cost(e) for e in range(3)]
