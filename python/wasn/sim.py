"""The task benchmark as a Gymnasium environment: put your own planner on
wasn's worlds.

:class:`Household` is the persistent household of ``wasn bench tasks``
(its world, its episode sequence, its executor and its costs), through
Gymnasium's ``Env`` API. With the same seed it gives the Rust benchmark's
episodes. Each ``reset`` starts the next episode of the sequence (or the
one ``options={"episode": i}`` names).

Actions are ``(kind, entity)``: ``kind`` one of :data:`ACTIONS` (goto,
lookAround, recognizeObject, localize, declare), ``entity`` an index into
:attr:`Household.entities` (rooms, then nodes, furniture, objects), or
``len(entities)`` for none (an engine's dummy node: something just
reported that the world has no name for; ignored by localize and
declare). :meth:`Household.action` turns an engine's
recommendation (IRIs) into one. The observation says where the robot is
and which objects the recogniser reported (look-alikes and false
positives included, as in the benchmark); ``info`` carries the IRIs and
the feature sets of unknown detections.

The reward is the benchmark's cost, negated, each step; a declaration
ends the episode with +1 when the target is in view, -1 when not (a wrong
declaration). The episode is truncated when the step budget is spent.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple

try:
    import gymnasium as gym
    import numpy as np
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - a clear message instead
    raise ImportError("wasn.sim needs gymnasium and numpy: pip install gymnasium") from e

from . import _wasn

ACTIONS = ("goto", "lookAround", "recognizeObject", "localize", "declare")
OMRKF = "https://w3id.org/wasn/omrkf#"
KINDS = ("room", "node", "furniture", "object")


class Household(gym.Env):
    """The benchmark's persistent household of ``rooms`` rooms (40: the
    headline household; 6, 8, 10: its small homes; any other size a home
    of its own) and its ``episodes`` episodes, for ``seed``."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, seed: int = 1, rooms: int = 40, episodes: int = 200, render_mode: Optional[str] = "ansi"):
        self.rooms, self.episodes = rooms, episodes
        self.render_mode = render_mode
        self._build(seed)

    def _build(self, seed: int) -> None:
        self.seed_value = seed
        self._sim = _wasn.Household(seed, self.rooms, self.episodes)
        sizes = self._sim.sizes()
        self._offsets = [sum(sizes[:k]) for k in range(4)]
        self.entities: List[str] = [
            self._sim.iri(kind, i) for kind, n in zip(KINDS, sizes) for i in range(n)
        ]
        _, nodes, _, objects = sizes
        self.observation_space = spaces.Dict({
            "at": spaces.Discrete(nodes),
            "objects": spaces.MultiBinary(objects),
            "unknown": spaces.Discrete(8),
        })
        # The last entity is none: a target the world has no name for.
        self.action_space = spaces.Tuple((spaces.Discrete(len(ACTIONS)), spaces.Discrete(len(self.entities) + 1)))
        self._next = 0
        self._episode: Optional[int] = None
        self._done = True

    @property
    def budget(self) -> int:
        """Steps per episode."""
        return self._sim.budget()

    def knowledge_base(self) -> str:
        """The world's knowledge base as authored (Turtle 1.2): load it
        into a :class:`wasn.Store` to run the engine on this world."""
        return self._sim.turtle()

    def _entity(self, index: int) -> Tuple[str, int]:
        for kind, start in reversed(list(zip(KINDS, self._offsets))):
            if index >= start:
                return kind, index - start
        raise ValueError(index)

    @property
    def no_entity(self) -> int:
        """The entity index of no entity: a target the world has no name
        for."""
        return len(self.entities)

    def action(self, action_iri: str, target_iri: Optional[str] = None) -> Tuple[int, int]:
        """The action for an engine's recommendation (``goal_reached`` is
        ``declare``, an action IRI or a local name). A target the world has
        no name for (a dummy node) is :attr:`no_entity`, which the executor
        treats as it treats the engine's."""
        local = action_iri[len(OMRKF):] if action_iri.startswith(OMRKF) else action_iri
        if local not in ACTIONS:
            raise ValueError(f"{action_iri!r} is none of the robot's actions {ACTIONS}")
        kind = ACTIONS.index(local)
        if target_iri is None:
            return kind, self.no_entity
        found = self._sim.resolve(target_iri)
        if found is None:
            return kind, self.no_entity
        k, i = found
        return kind, self._offsets[KINDS.index(k)] + i

    def _observe(self, percept) -> Tuple[Dict[str, Any], Dict[str, Any]]:
        at, objects, features = percept
        seen = np.zeros(self.observation_space["objects"].n, dtype=np.int8)
        seen[objects] = 1
        obs = {"at": at, "objects": seen, "unknown": min(len(features), 7)}
        info = {
            "episode": self._episode,
            "at": self._sim.iri("node", at),
            "objects": [self._sim.iri("object", o) for o in objects],
            "features": features,
            "target": self._sim.iri("object", self._target),
        }
        self._percept = percept
        return obs, info

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        """The next episode of the sequence. The world is the
        constructor's seed's, so the spaces never change; a ``seed`` here
        picks the episode the sequence goes on from (``seed`` modulo the
        episodes, so a seeded reset is reproducible); ``options={"episode":
        i}`` picks one."""
        super().reset(seed=seed)
        if seed is not None:
            self._next = seed % self.episodes
        episode = (options or {}).get("episode", self._next)
        target, start, recorded, percept = self._sim.start(episode)
        self._episode, self._next = episode, (episode + 1) % self.episodes
        self._target, self._recorded, self._done = target, recorded, False
        self._cost = 0.0
        self._verdict = None
        obs, info = self._observe(percept)
        info["start"] = self._sim.iri("node", start)
        info["recorded_at"] = self._sim.iri("node", recorded)
        return obs, info

    def step(self, action):
        if self._done:
            raise RuntimeError("the episode has ended: call reset()")
        if not self.action_space.contains(tuple(np.int64(a) for a in action)):
            raise ValueError(f"{action!r} is not in the action space {self.action_space}")
        kind, index = int(action[0]), int(action[1])
        name = ACTIONS[kind]
        if name == "declare":
            found = self._sim.target_in_view()
            self._done = True
            self._verdict = "Success" if found else "WrongDeclaration"
            obs, info = self._observe(self._percept)
            info.update(self._counters(), verdict=self._verdict, success=found)
            return obs, 1.0 if found else -1.0, True, False, info
        if name == "localize" or index == self.no_entity:
            verdict, percept = self._sim.act(name)
        else:
            verdict, percept = self._sim.act(name, *self._entity(index))
        self._verdict = verdict
        counters = self._counters()
        reward = -(counters["cost"] - self._cost)
        self._cost = counters["cost"]
        truncated = counters["exhausted"]
        self._done = truncated
        obs, info = self._observe(percept)
        info.update(counters, verdict=verdict, success=False)
        return obs, reward, False, truncated, info

    def _counters(self) -> Dict[str, Any]:
        cost, steps, epistemic, infeasible, pointless, exhausted = self._sim.counters()
        return {"cost": cost, "steps": steps, "epistemic": epistemic, "infeasible": infeasible,
                "pointless": pointless, "exhausted": exhausted}

    def oracle_cost(self, episode: Optional[int] = None) -> float:
        """The oracle's cost on an episode (the benchmark's reference):
        the current one by default."""
        return self._sim.oracle_cost(self._episode if episode is None else episode)

    def known(self, episode: Optional[int] = None) -> Dict[str, Any]:
        """What the robot knows of an episode, in the format ``wasn bench
        tasks --export-worlds`` writes (``wasn-episode/1``): nodes, edges,
        furniture, objects where recorded, the target, the start, the
        budget and the perception rates."""
        import json

        return json.loads(self._sim.episode_json(self._episode if episode is None else episode))

    def moved(self, episode: Optional[int] = None) -> bool:
        """Whether the episode's target is not where the knowledge base
        records it (for evaluation)."""
        return self._sim.moved(self._episode if episode is None else episode)

    def truth(self, episode: Optional[int] = None) -> List[Tuple[int, Optional[int]]]:
        """Where every object truly is in an episode: (furniture, the
        object it is hidden behind). Hidden from agents; for evaluation."""
        return self._sim.truth(self._episode if episode is None else episode)

    def render(self) -> str:
        """The episode as text: where the robot is, what it saw, the cost."""
        if self._episode is None:
            return "no episode: call reset()"
        at, objects, features = self._percept
        c = self._counters()
        seen = ", ".join(self._sim.iri("object", o).rsplit("#", 1)[-1] for o in objects) or "nothing"
        extra = f" and {len(features)} unknown detection(s)" if features else ""
        return (f"episode {self._episode}, step {c['steps']}/{self.budget}: at node{at}, sees {seen}{extra}; "
                f"cost {c['cost']:.1f}" + (f"; last: {self._verdict}" if self._verdict else ""))


# `gymnasium.make("wasn/Household-v0", seed=…, rooms=…)`.
if "wasn/Household-v0" not in gym.registry:
    gym.register(id="wasn/Household-v0", entry_point="wasn.sim:Household")
