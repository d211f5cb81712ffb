#!/usr/bin/env python3
"""An outside peer for `wasn bench tasks`: a POUCT searcher (pomdp_py, as in
its Multi-Object Search examples) on the benchmark's persistent household,
through the Python package's Gymnasium environment (`wasn.sim.Household`:
the benchmark's own episodes, executor and costs), or on the episodes that

    wasn bench tasks --export-worlds DIR

wrote (one directory per cell: episode-NNN.json, what the robot knows, and
truth-NNN.json, the hidden truth; format in src/workload/export.rs), with
this script's own model of the recogniser.

    python3 benches/pomdp_search.py --household 40 --seed 1 --summary pouct.csv
    python3 benches/pomdp_search.py --check DIR/CELL        # parse and validate only
    python3 benches/pomdp_search.py DIR/CELL --summary pouct.csv [--episodes N]

`--check` needs nothing but the standard library (a test runs it); planning
needs `pip install pomdp-py`. The summary has the columns of results.csv, so
`wasn bench tasks --peer pouct.csv` puts it into the table and the plots.

The POMDP. State: the robot's node, the target's furniture spot, whether it
is hidden, whether the robot has looked around here, whether it declared.
Prior: PRIOR_RECORDED on the recorded furniture, the rest spread over the
other furniture, MOVE_SAME_ROOM of it in the recorded room; hidden with
probability PRIOR_HIDDEN. Actions: move to one of the MOVES nodes of highest
belief (re-chosen after every real step), look (around everything at the
node: cost 1, reveals what is hidden there), declare. Observation: whether
the target is reported, with the exported miss rate, and a false report
rate at a node of p_confuse per look-alike recorded there plus p_fp * fp_known
/ 20. Reward: minus the cost of each action, +100 for declaring with the
target in view, -100 otherwise. Same step budget as the other agents.

Planner settings, pinned: POUCT with NUM_SIMS simulations per decision (no
time limit), max depth MAX_DEPTH, discount DISCOUNT, exploration constant
EXPLORATION, random rollouts, Python's random seeded per episode.
"""

import argparse
import collections
import json
import math
import os
import random
import sys
import time

NUM_SIMS = 1000
MAX_DEPTH = 12
DISCOUNT = 0.95
EXPLORATION = 50.0
MOVES = 6
PRIOR_RECORDED = 0.7
MOVE_SAME_ROOM = 0.6
PRIOR_HIDDEN = 0.15

COLUMNS = (
    "world,rooms,p_move,p_fp,p_confuse,agent,episodes,success,success_low,"
    "success_high,cost,cost_ratio,cost_ratio_moved,cost_ratio_still,moved_episodes,"
    "epistemic,wrong_declarations,infeasible,pointless,fp_failures,latency_p50_ms,"
    "latency_p99_ms"
)


class FormatError(Exception):
    """An exported file that does not follow wasn-episode/1 or wasn-truth/1."""


# ---------------------------------------------------------------- reading


def _need(d, key, kind, where):
    if not isinstance(d, dict) or key not in d:
        raise FormatError(f"{where}: missing {key!r}")
    v = d[key]
    if kind is int and (not isinstance(v, int) or isinstance(v, bool)):
        raise FormatError(f"{where}: {key!r} is not an integer")
    if kind is float and not isinstance(v, (int, float)):
        raise FormatError(f"{where}: {key!r} is not a number")
    if kind in (list, str, dict) and not isinstance(v, kind):
        raise FormatError(f"{where}: {key!r} is not a {kind.__name__}")
    return v


def _ids(items, where):
    for i, item in enumerate(items):
        if _need(item, "id", int, where) != i:
            raise FormatError(f"{where}: ids are not 0, 1, 2, ... (item {i})")


def load_episode(path):
    """Reads and validates one episode-NNN.json."""
    with open(path, encoding="utf-8") as f:
        ep = json.load(f)
    if _need(ep, "format", str, path) != "wasn-episode/1":
        raise FormatError(f"{path}: format is not wasn-episode/1")
    nodes = _need(ep, "nodes", list, path)
    furniture = _need(ep, "furniture", list, path)
    objects = _need(ep, "objects", list, path)
    _ids(nodes, path)
    _ids(furniture, path)
    _ids(objects, path)
    for e in _need(ep, "edges", list, path):
        for k in ("a", "b"):
            if not 0 <= _need(e, k, int, path) < len(nodes):
                raise FormatError(f"{path}: an edge names node {e[k]}, not in nodes")
        if _need(e, "cost", float, path) <= 0:
            raise FormatError(f"{path}: an edge cost is not positive")
    for fu in furniture:
        if not 0 <= _need(fu, "node", int, path) < len(nodes):
            raise FormatError(f"{path}: furniture {fu['id']} is at no node")
        _need(fu, "room", int, path)
    for o in objects:
        if not 0 <= _need(o, "recorded_furniture", int, path) < len(furniture):
            raise FormatError(f"{path}: object {o['id']} is recorded on no furniture")
        _need(o, "category", int, path)
        _need(o, "features", list, path)
    if not 0 <= _need(ep, "target", int, path) < len(objects):
        raise FormatError(f"{path}: the target is no object")
    if not 0 <= _need(ep, "start", int, path) < len(nodes):
        raise FormatError(f"{path}: the start is no node")
    if _need(ep, "budget", int, path) <= 0:
        raise FormatError(f"{path}: the budget is not positive")
    perception = _need(ep, "perception", dict, path)
    for k in ("miss", "p_fp", "fp_known", "p_confuse", "p_move", "move_behind"):
        v = _need(perception, k, float, path)
        if not 0.0 <= v <= 1.0:
            raise FormatError(f"{path}: perception {k} = {v} is not a probability")
    _need(ep, "world", str, path)
    _need(ep, "rooms", int, path)
    return ep


def load_truth(path, ep):
    """Reads one truth-NNN.json and checks it against its episode."""
    with open(path, encoding="utf-8") as f:
        truth = json.load(f)
    if _need(truth, "format", str, path) != "wasn-truth/1":
        raise FormatError(f"{path}: format is not wasn-truth/1")
    if _need(truth, "target", int, path) != ep["target"]:
        raise FormatError(f"{path}: the target differs from the episode's")
    _need(truth, "moved", bool, path)
    objects = _need(truth, "objects", list, path)
    if len(objects) != len(ep["objects"]):
        raise FormatError(f"{path}: {len(objects)} objects, the episode has {len(ep['objects'])}")
    _ids(objects, path)
    for o in objects:
        if not 0 <= _need(o, "furniture", int, path) < len(ep["furniture"]):
            raise FormatError(f"{path}: object {o['id']} is on no furniture")
        b = o.get("behind")
        if b is not None and (not isinstance(b, int) or not 0 <= b < len(objects)):
            raise FormatError(f"{path}: object {o['id']} is behind no object")
        if b is not None and objects[b]["furniture"] != o["furniture"]:
            raise FormatError(f"{path}: object {o['id']} is behind an object elsewhere")
    return truth


def load_cell(directory, limit=None):
    """Every (episode, truth) pair of one exported cell, in order."""
    names = sorted(n for n in os.listdir(directory) if n.startswith("episode-") and n.endswith(".json"))
    if not names:
        raise FormatError(f"{directory}: no episode-NNN.json files")
    out = []
    for name in names[:limit]:
        ep = load_episode(os.path.join(directory, name))
        truth_path = os.path.join(directory, "truth-" + name[len("episode-"):])
        if not os.path.exists(truth_path):
            raise FormatError(f"{truth_path}: missing")
        out.append((ep, load_truth(truth_path, ep)))
    return out


# ---------------------------------------------------------------- the world


class World:
    """Distances and the true perception of one episode (the same model as
    src/workload/env.rs)."""

    def __init__(self, ep, truth, seed):
        self.ep, self.truth = ep, truth
        n = len(ep["nodes"])
        self.adj = collections.defaultdict(list)
        for e in ep["edges"]:
            self.adj[e["a"]].append(e["b"])
            self.adj[e["b"]].append(e["a"])
        self._dist = {}
        self.n = n
        self.rng = random.Random(seed)
        self.fnode = [f["node"] for f in ep["furniture"]]
        self.target = ep["target"]
        self.p = ep["perception"]

    def dist(self, a, b):
        if a not in self._dist:
            d = {a: 0}
            q = collections.deque([a])
            while q:
                v = q.popleft()
                for u in self.adj[v]:
                    if u not in d:
                        d[u] = d[v] + 1
                        q.append(u)
            self._dist[a] = d
        return self._dist[a].get(b, self.n)

    def true_node(self, o):
        return self.fnode[self.truth["objects"][o]["furniture"]]

    def visible(self, o, at, revealed):
        t = self.truth["objects"][o]
        return self.fnode[t["furniture"]] == at and (t["behind"] is None or revealed)

    def target_reported(self, at, revealed, path):
        """Whether the recogniser reports the target at `at`."""
        objs, p, rng = self.ep["objects"], self.p, self.rng
        cat = objs[self.target]["category"]
        reported = False
        for o in range(len(objs)):
            if not self.visible(o, at, revealed) or rng.random() < p["miss"]:
                continue
            seen = o
            if rng.random() < p["p_confuse"]:
                alike = [x for x in range(len(objs)) if x != o and objs[x]["category"] == objs[o]["category"]]
                if objs[o]["category"] == cat and o != self.target:
                    seen = self.target
                elif alike:
                    seen = rng.choice(alike)
            reported |= seen == self.target
        if rng.random() < p["p_fp"] and rng.random() < p["fp_known"]:
            near = set(path) | set(self.adj[at])
            cands = [o for o in range(len(objs))
                     if self.fnode[objs[o]["recorded_furniture"]] in near and not self.visible(o, at, revealed)]
            if cands and rng.choice(cands) == self.target:
                reported = True
        return reported

    def oracle_cost(self):
        t = self.truth["objects"][self.target]
        return self.dist(self.ep["start"], self.fnode[t["furniture"]]) + (1.0 if t["behind"] is not None else 0.0)


class Simulated:
    """The world the planner acts in, simulated here from an exported
    episode and its truth (`World`)."""

    def __init__(self, world):
        self.world = world
        self.robot, self.revealed, self.path = world.ep["start"], False, [world.ep["start"]]

    def first(self):
        return self.world.target_reported(self.robot, self.revealed, self.path)

    def move(self, node):
        cost = self.world.dist(self.robot, node)
        self.robot, self.revealed = node, False
        self.path.append(node)
        return cost, self.world.target_reported(self.robot, self.revealed, self.path)

    def look(self):
        self.revealed = True
        return 1.0, self.world.target_reported(self.robot, self.revealed, self.path)

    over = False

    def declare(self):
        return self.world.visible(self.world.target, self.robot, self.revealed)


class Benchmark:
    """The world the planner acts in, as `wasn bench tasks` runs it
    (`wasn.sim.Household`): every action through the benchmark's executor,
    every report from its recogniser, its costs."""

    def __init__(self, env, episode):
        self.env = env
        _, self.info = env.reset(options={"episode": episode})
        self.target = self.info["target"]
        self.cost = 0.0
        self.over = False

    def _step(self, kind, iri):
        from wasn.sim import ACTIONS

        _, _, _, truncated, info = self.env.step((ACTIONS.index(kind), self.env.action(kind, iri)[1]))
        cost, self.cost = info["cost"] - self.cost, info["cost"]
        self.over = truncated
        return cost, self.target in info["objects"]

    def first(self):
        return self.target in self.info["objects"]

    def move(self, node):
        return self._step("goto", self.env._sim.iri("node", node))

    def look(self):
        # Around everything at the robot's node.
        return self._step("lookAround", self.env._sim.iri("node", self.env._percept[0]))

    def declare(self):
        from wasn.sim import ACTIONS

        if self.over:
            return False
        _, _, _, _, info = self.env.step((ACTIONS.index("declare"), 0))
        return info["success"]


# ---------------------------------------------------------------- the POMDP


def pouct_episode(ep, actor, seed):
    """One episode with POUCT, acting in `actor` (`Simulated` or
    `Benchmark`); returns (end, cost, steps, looks, decision seconds)."""
    import pomdp_py

    # The robot's map, for planning: distances only, no truth.
    world = World(ep, None, seed)
    random.seed(seed)
    objs, fnode, p = ep["objects"], world.fnode, ep["perception"]
    target = ep["target"]
    recorded = objs[target]["recorded_furniture"]
    cat = objs[target]["category"]
    alike_at = collections.Counter(fnode[o["recorded_furniture"]] for o in objs
                                   if o["category"] == cat and o["id"] != target)
    rooms = [f["room"] for f in ep["furniture"]]

    def p_false(node):
        return min(0.5, p["p_confuse"] * alike_at[node] + p["p_fp"] * p["fp_known"] / 20)

    class S(pomdp_py.State):
        def __init__(self, robot, spot, hidden, revealed, done):
            self.t = (robot, spot, hidden, revealed, done)

        def __hash__(self):
            return hash(self.t)

        def __eq__(self, o):
            return isinstance(o, S) and self.t == o.t

        def in_view(self):
            robot, spot, hidden, revealed, _ = self.t
            return fnode[spot] == robot and (not hidden or revealed)

    class A(pomdp_py.Action):
        def __init__(self, kind, node=None):
            self.t = (kind, node)

        def __hash__(self):
            return hash(self.t)

        def __eq__(self, o):
            return isinstance(o, A) and self.t == o.t

    class O(pomdp_py.Observation):
        def __init__(self, seen):
            self.seen = seen

        def __hash__(self):
            return hash(self.seen)

        def __eq__(self, o):
            return isinstance(o, O) and self.seen == o.seen

    class T(pomdp_py.TransitionModel):
        def sample(self, s, a):
            robot, spot, hidden, revealed, done = s.t
            kind, node = a.t
            if kind == "move":
                return S(node, spot, hidden, False, done)
            if kind == "look":
                return S(robot, spot, hidden, True, done)
            return S(robot, spot, hidden, revealed, True)

    class Z(pomdp_py.ObservationModel):
        def probability(self, o, s, a):
            if a.t[0] == "declare":
                return 1.0 if o.seen is None else 0.0
            if o.seen is None:
                return 0.0
            q = (1 - p["miss"]) if s.in_view() else p_false(s.t[0])
            return q if o.seen else 1 - q

        def sample(self, s, a):
            if a.t[0] == "declare":
                return O(None)
            q = (1 - p["miss"]) if s.in_view() else p_false(s.t[0])
            return O(random.random() < q)

    class R(pomdp_py.RewardModel):
        def sample(self, s, a, s2):
            kind, node = a.t
            if s.t[4]:
                return 0.0
            if kind == "move":
                return -world.dist(s.t[0], node)
            if kind == "look":
                return -1.0
            return 100.0 if s.in_view() else -100.0

    class P(pomdp_py.RolloutPolicy):
        def __init__(self):
            self.actions = [A("look"), A("declare")]

        def get_all_actions(self, state=None, history=None):
            return self.actions

        def rollout(self, state, history=None):
            return random.choice(self.actions)

    def prior():
        same = [f for f in range(len(fnode)) if f != recorded and rooms[f] == rooms[recorded]]
        other = [f for f in range(len(fnode)) if f != recorded and rooms[f] != rooms[recorded]]
        rest = 1 - PRIOR_RECORDED
        b = {recorded: PRIOR_RECORDED if (same or other) else 1.0}
        for group, share in ((same, MOVE_SAME_ROOM if other else 1.0), (other, 1 - MOVE_SAME_ROOM if same else 1.0)):
            for f in group:
                b[f] = rest * share / len(group)
        return b

    def histogram(spots, robot, revealed):
        h = {}
        for f, m in spots.items():
            for hidden, ph in ((False, 1 - PRIOR_HIDDEN), (True, PRIOR_HIDDEN)):
                if m * ph > 0:
                    h[S(robot, f, hidden, revealed, False)] = m * ph
        return pomdp_py.Histogram(h)

    def spots_of(belief):
        spots = collections.defaultdict(float)
        for s in belief.histogram:
            spots[s.t[1]] += belief[s]
        return spots

    policy = P()
    robot, revealed, path = ep["start"], False, [ep["start"]]
    belief = histogram(prior(), robot, revealed)
    agent = pomdp_py.Agent(belief, policy, T(), Z(), R())
    cost, steps, looks, times = 0.0, 0, 0, []
    # The first percept, on arrival at the start.
    obs = O(actor.first())
    belief = pomdp_py.update_histogram_belief(belief, A("look"), obs, Z(), T(), static_transition=True)
    agent.set_belief(belief)
    while steps < ep["budget"] and not actor.over:
        by_node = collections.defaultdict(float)
        for f, m in spots_of(agent.belief).items():
            by_node[fnode[f]] += m
        best = sorted((n for n in by_node if n != robot), key=lambda n: (-by_node[n], n))[:MOVES]
        policy.actions = [A("look"), A("declare")] + [A("move", n) for n in best]
        planner = pomdp_py.POUCT(max_depth=MAX_DEPTH, discount_factor=DISCOUNT, num_sims=NUM_SIMS,
                                 planning_time=-1.0, exploration_const=EXPLORATION, rollout_policy=policy)
        # A fresh tree each step: the action set changes with the belief.
        if hasattr(agent, "tree"):
            agent.tree = None
        t0 = time.perf_counter()
        action = planner.plan(agent)
        times.append(time.perf_counter() - t0)
        steps += 1
        kind, node = action.t
        if kind == "declare":
            visible = actor.declare()
            return ("success" if visible else "wrong_declaration"), cost, steps, looks, times
        if kind == "move":
            spent, seen = actor.move(node)
            robot, revealed = node, False
            path.append(node)
        else:
            spent, seen = actor.look()
            looks += 1
            revealed = True
        cost += spent
        obs = O(seen)
        spots = spots_of(agent.belief)
        new = {}
        for f, m in spots.items():
            for hidden, ph in ((False, 1 - PRIOR_HIDDEN), (True, PRIOR_HIDDEN)):
                s = S(robot, f, hidden, revealed, False)
                new[s] = m * ph * Z().probability(obs, s, action)
        total = sum(new.values())
        if total <= 0:
            belief = histogram(spots, robot, revealed)
        else:
            belief = pomdp_py.Histogram({s: v / total for s, v in new.items()})
        agent.set_belief(belief)
    return "budget", cost, steps, looks, times


# ---------------------------------------------------------------- reporting


def wilson(k, n):
    if n == 0:
        return 0.0, 1.0
    z = 1.96
    ph = k / n
    d = 1 + z * z / n
    c = (ph + z * z / (2 * n)) / d
    h = z * math.sqrt(ph * (1 - ph) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def percentile(v, q):
    if not v:
        return 0.0
    v = sorted(v)
    return v[int(round((len(v) - 1) * q))]


def summary_row(ep0, results):
    n = len(results)
    wins = sum(r["end"] == "success" for r in results)
    lo, hi = wilson(wins, n)
    mean = lambda xs: sum(xs) / len(xs) if xs else 0.0

    def ratio(pick):
        sel = [r for r in results if pick(r)]
        o = mean([r["oracle"] for r in sel])
        return mean([r["cost"] for r in sel]) / o if o > 0 else 0.0

    ms = [t * 1e3 for r in results for t in r["times"]]
    p = ep0["perception"]
    return ",".join(str(x) for x in [
        ep0["world"], ep0["rooms"], p["p_move"], p["p_fp"], p["p_confuse"], "pouct", n,
        f"{wins / n:.4f}", f"{lo:.4f}", f"{hi:.4f}", f"{mean([r['cost'] for r in results]):.3f}",
        f"{ratio(lambda r: True):.3f}", f"{ratio(lambda r: r['moved']):.3f}",
        f"{ratio(lambda r: not r['moved']):.3f}", sum(r["moved"] for r in results),
        f"{mean([r['looks'] for r in results]):.3f}",
        f"{sum(r['end'] == 'wrong_declaration' for r in results) / n:.4f}", "0.000", "0.000", 0,
        f"{percentile(ms, 0.5):.3f}", f"{percentile(ms, 0.99):.3f}",
    ])


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("cell", nargs="?", help="one exported cell directory (episode-NNN.json, truth-NNN.json)")
    ap.add_argument("--household", type=int, metavar="ROOMS",
                    help="the benchmark's household of ROOMS rooms through wasn.sim instead of exported files")
    ap.add_argument("--seed", type=int, default=1, help="the benchmark's seed (with --household)")
    ap.add_argument("--check", action="store_true", help="only parse and validate the files")
    ap.add_argument("--episodes", type=int, help="the first N episodes only")
    ap.add_argument("--summary", help="write the summary row (results.csv columns) here")
    ap.add_argument("--per-episode", help="write one row per episode here")
    args = ap.parse_args(argv)
    if args.household:
        return run_household(args)
    if not args.cell:
        ap.error("give an exported cell directory or --household ROOMS")
    try:
        cell = load_cell(args.cell, args.episodes)
    except (FormatError, OSError, json.JSONDecodeError) as e:
        print(f"pomdp_search: {e}", file=sys.stderr)
        return 1
    if args.check:
        print(f"ok: {len(cell)} episodes in {args.cell}")
        return 0
    try:
        import pomdp_py  # noqa: F401
    except ImportError:
        print("pomdp_search: pomdp_py is missing: pip install pomdp-py", file=sys.stderr)
        return 2
    results = []
    for i, (ep, truth) in enumerate(cell):
        world = World(ep, truth, 0)
        actor = Simulated(World(ep, truth, 1000 + i))
        end, cost, steps, looks, times = pouct_episode(ep, actor, seed=1000 + i)
        results.append(dict(end=end, cost=cost, steps=steps, looks=looks, times=times,
                            moved=truth["moved"], oracle=world.oracle_cost()))
        print(f"episode {i}: {end} cost {cost:.0f} steps {steps} "
              f"{1e3 * sum(times) / max(1, len(times)):.0f} ms/decision", file=sys.stderr)
    return report(cell[0][0], results, args)


def run_household(args):
    """POUCT on the benchmark's household through wasn.sim."""
    try:
        import pomdp_py  # noqa: F401
        from wasn.sim import Household
    except ImportError as e:
        print(f"pomdp_search: {e.name} is missing (pip install pomdp-py; the wasn package: python/)",
              file=sys.stderr)
        return 2
    episodes = args.episodes or 200
    # The benchmark's household has 200 episodes; more make its sequence
    # longer.
    env = Household(seed=args.seed, rooms=args.household, episodes=max(200, episodes))
    results = []
    first = None
    for i in range(episodes):
        ep = env.known(i)
        first = first or ep
        end, cost, steps, looks, times = pouct_episode(ep, Benchmark(env, i), seed=1000 + i)
        results.append(dict(end=end, cost=cost, steps=steps, looks=looks, times=times,
                            moved=env.moved(i), oracle=env.oracle_cost(i)))
        print(f"episode {i}: {end} cost {cost:.0f} steps {steps} "
              f"{1e3 * sum(times) / max(1, len(times)):.0f} ms/decision", file=sys.stderr)
    return report(first, results, args)


def report(ep0, results, args):
    row = summary_row(ep0, results)
    print(COLUMNS)
    print(row)
    if args.summary:
        with open(args.summary, "w", encoding="utf-8") as f:
            f.write(COLUMNS + "\n" + row + "\n")
    if args.per_episode:
        with open(args.per_episode, "w", encoding="utf-8") as f:
            f.write("episode,end,cost,steps,looks,moved,oracle_cost,decision_ms_mean\n")
            for i, r in enumerate(results):
                f.write(f"{i},{r['end']},{r['cost']},{r['steps']},{r['looks']},{r['moved']},"
                        f"{r['oracle']},{1e3 * sum(r['times']) / max(1, len(r['times'])):.3f}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
