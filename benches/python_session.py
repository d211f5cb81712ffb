"""What the Python binding adds to a decision: the same session requests
timed inside the Rust session (``Session.reply_timed``) and around the
Python call (the request's JSON, the native call, the ``Step`` and the
fields a robot's loop reads: status and recommendation), in one run on one
store.

The requests come from a robot that follows every recommendation in a
generated household (``wasn generate``, 40 rooms): at each place it
reports what the knowledge base keeps near it. The knowledge is right, so
the episodes are short; each request is still a full improvisation cycle.

    python benches/python_session.py --wasn target/release/wasn --rooms 40 --episodes 200

It also times ``wasn.sim.Household.step`` (Gymnasium) on the same
household: gotos to every node in turn, each a full executor step with its
percept.

Build the package in release first (``maturin develop --release
--manifest-path python/Cargo.toml``). Prints p50 and mean of both, and
the overhead ratio; docs/performance.md keeps the figures.
"""

import argparse
import json
import statistics
import subprocess
import tempfile
import time

import wasn

OMRKF = "https://w3id.org/wasn/omrkf#"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--wasn", required=True, help="the wasn binary (for `wasn generate`)")
    ap.add_argument("--rooms", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--episodes", type=int, default=200)
    args = ap.parse_args()

    with tempfile.NamedTemporaryFile(suffix=".ttl") as kb:
        subprocess.run(
            [args.wasn, "--memory", "generate", "--rooms", str(args.rooms), "--seed", str(args.seed), "-o", kb.name],
            check=True, capture_output=True,
        )
        store = wasn.Store.memory()
        store.load(kb.name)
    near = {}
    for row in store.query(f"SELECT ?x ?n WHERE {{ ?x <{OMRKF}near> ?n . ?n a <{OMRKF}TopologicalNode> }}"):
        near.setdefault(row["n"], []).append(row["x"])
    objects = [r["x"] for r in store.query(f"SELECT ?x WHERE {{ ?x a <{OMRKF}PhysicalObject> }} ORDER BY ?x")]
    nodes = sorted(near)

    session = store.session(persist=False)
    native = session._transport.native
    rust, python, explained = [], [], []

    def send(request):
        # The same request twice would not be the same cycle: one call,
        # timed both inside (Rust) and around (Python).
        start = time.perf_counter()
        reply, inner = native.reply_timed(json.dumps(request))
        step = wasn.Step(reply)
        step.status, step.recommendation  # what a robot's loop reads
        python.append(time.perf_counter() - start)
        rust.append(inner)
        # And with the explanation read too (the response's JSON written
        # in Rust and read in Python).
        step.explanation
        explained.append(time.perf_counter() - start)
        return step

    for e in range(args.episodes):
        target = objects[(e * 7919) % len(objects)]
        at = nodes[(e * 104729) % len(nodes)]
        step = send({"op": "goal", "target": target, "at": at, "objects": near.get(at, [])})
        for _ in range(30):
            if step.status != "searching" or step.recommendation is None:
                break
            rec = step.recommendation
            if rec.action == OMRKF + "goto" and rec.target in near:
                at = rec.target
            seen = list(near.get(at, []))
            if target in seen:
                seen.remove(target)
                seen.append(target)
            step = send({"op": "observe", "at": at, "objects": seen})
        if step.status != "idle":
            send({"op": "outcome", "success": step.status == "goal_reached"})

    from wasn.sim import ACTIONS, Household

    env = Household(seed=args.seed, rooms=args.rooms, episodes=args.episodes)
    steps = []
    goto = ACTIONS.index("goto")
    nodes_in_env = env.observation_space["at"].n
    for e in range(args.episodes):
        env.reset(options={"episode": e})
        for k in range(env.budget):
            node = env.action("goto", env._sim.iri("node", (e * 31 + k * 7) % nodes_in_env))
            start = time.perf_counter()
            _, _, terminated, truncated, _ = env.step((goto, node[1]))
            steps.append(time.perf_counter() - start)
            if terminated or truncated:
                break

    ms = lambda xs: 1e3 * xs  # noqa: E731
    p50r, p50p = statistics.median(rust), statistics.median(python)
    meanr, meanp = statistics.fmean(rust), statistics.fmean(python)
    print(json.dumps({
        "requests": len(rust),
        "rust_p50_ms": round(ms(p50r), 4),
        "python_p50_ms": round(ms(p50p), 4),
        "rust_mean_ms": round(ms(meanr), 4),
        "python_mean_ms": round(ms(meanp), 4),
        "overhead_p50": round(p50p / p50r - 1, 4),
        "overhead_mean": round(meanp / meanr - 1, 4),
        "explained_p50_ms": round(ms(statistics.median(explained)), 4),
        "overhead_explained_p50": round(statistics.median(explained) / p50r - 1, 4),
        "overhead_explained_mean": round(statistics.fmean(explained) / meanr - 1, 4),
        "gym_steps": len(steps),
        "gym_step_p50_us": round(1e6 * statistics.median(steps), 2),
        "gym_step_mean_us": round(1e6 * statistics.fmean(steps), 2),
    }, indent=1))


if __name__ == "__main__":
    main()
