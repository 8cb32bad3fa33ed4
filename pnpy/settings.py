"""Settings files: the choice policy and learning parameters, kept apart from the plans.

A settings file is YAML (safe-loaded) with any of::

    policy: greedy        # static | ucbvi | greedy | random
    sigma: 20             # UCBVI's bonus parameter
    optimistic: true      # untried pairs start at Q = H - h
    paper: false          # the paper's learner configuration (see LearnerConfig, PAPER_LEARNER)
    memory: 2000          # counts halve every 2,000 tours, for visitors who change (default: never)
    seed: 0

Command-line options override it. Plans are never edited to change how choices are made.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TypedDict

from pnpy.core.diagnostics import PlanError
from pnpy.core.located_yaml import load_located_file

POLICIES = ("static", "ucbvi", "greedy", "random")
"""The choice policies, everywhere one is named (settings, command lines, the ROS node)."""
KEYS: dict[str, type | tuple[type, ...]] = {
    "policy": str, "sigma": (int, float), "optimistic": bool, "paper": bool, "seed": int, "memory": (int, float),
}

DEFAULT_SIGMA = 20.0
"""UCBVI's bonus parameter: the paper's sigma = 20 (a fast decay, for a real deployment)."""


class DeploymentOptions(TypedDict):
    """What `LearnerConfig.deployment_options()` gives `Deployment(...)`."""

    condition_features: bool
    reward_all_steps: bool


@dataclass(frozen=True)
class LearnerConfig:
    """How the learning layer builds its MDP and its UCBVI agent: the one set of defaults read by
    the session, the study, `pnpy run`, the ROS node and settings files.

    The defaults are pnpy's (docs/learning.md, "pnpy's learner and the paper's"): optimism for
    untried pairs, counts shared by the stages (a time-homogeneous model, as Azar et al.), Q
    capped at H - h, the plans' condition features in the state and the plans' `learning:
    reward:` deciding which steps pay. `PAPER_LEARNER` is the paper's configuration.
    """

    sigma: float = DEFAULT_SIGMA
    optimistic: bool = True
    """Untried pairs start at Q = H - h (False: Q = 0, the paper's sparse update)."""
    stage_counts: bool = False
    """One set of counts per stage h, as the paper (False: shared by all stages)."""
    cap_q: bool = True
    """Q capped at H - h like V (the paper caps V only)."""
    bonus: str = "hoeffding"
    """UCBVI's exploration bonus: "hoeffding" (the paper's sqrt(1/N) + (H-h)/(sigma N)) or
    "bernstein" (scales with the returns' observed variance; explored less and measured worse
    on the museum, docs/museum.md)."""
    bonus_scale: float = 1.0
    """Factor on the whole exploration bonus."""
    bonus_range: str = "bound"
    """The range in the bonus's (range)/(sigma N) term: "bound" (the option's return bound from the
    nets, with `net_bounds`: the most reward the option can still lead to, at most H - h) or
    "horizon" (the paper's H - h). "bound" took a larger share of the best fixed policy's gain on
    the visitor models taken together, and on the one that gains least (docs/museum.md, "The
    bonus's range")."""
    untried: str = "propagate"
    """How an untried pair's optimism spreads: "propagate" (its state is worth the pair's bound)
    or "local" (tried when its state is reached, the state worth its best tried action)."""
    greedy_pessimism: float = 0.3
    """The greedy policy's lower confidence bound, Q - c sqrt(1/N) at every pair (0: the plain
    estimate): a pair seen a few times cannot win by luck (docs/museum.md, "What the simulation
    gives")."""
    optimism: str = "step"
    """Where the bonus counts: "step" (the pair taken now only, what follows valued by the greedy
    lower confidence bound: a visitor is not walked into every little-known part of the tour) or
    "path" (UCBVI as Azar et al. and the paper: the bonuses of the whole path add up)."""
    share: float = 0.2
    """Weight in [0, 1] at which a step also counts for its siblings, the states that differ only in
    which feature places are marked, as many of them (pnpy.learning.sharing; 0: each state learns
    alone; docs/museum.md, "Evidence sharing")."""
    share_conditions: bool = False
    """Share evidence across the condition bits too (`EvidenceSharing(across_conditions=True)`): a
    condition in the state (`visitorAsked`) then costs the learner less."""
    share_cap: float = 10.0
    """The most shared evidence one pair takes, in steps: a prior of bounded strength, so a pair's
    own steps soon outweigh what its siblings saw (inf: no bound, measured worse on the other
    gallery)."""
    memory: float = math.inf
    """Half-life of the learner's counts in tours (discounted counts, `UCBVI(memory=)`): what was
    seen long ago weighs less, so the bonus re-opens choices not tried lately and the learner
    follows visitors whose tastes change (inf: the stationary UCBVI; docs/learning.md, "Visitors
    who change")."""
    warm_cap: float = math.inf
    """The most steps one pair takes from the store when a session warm-starts: a pair the earlier
    policy chose often counts as this many (inf: every stored step at full weight). The static
    tour's choices can be confounded with what the visitor did, docs/museum.md."""
    net_bounds: bool = True
    """Optimism bounded by the nets: an option is worth at most the rewarded steps the plan
    still allows after it (the paper: H - h for every option)."""
    condition_features: bool = True
    """The conditions a plan names in `learning: features:` are state bits (the paper: none)."""
    reward_all_steps: bool = False
    """Every step's engagement is a reward, as the paper (False: the plans' `learning: reward:`)."""

    def deployment_options(self) -> DeploymentOptions:
        """What `Deployment(...)` / `load_deployment(...)` take from this configuration."""
        return {"condition_features": self.condition_features, "reward_all_steps": self.reward_all_steps}


PAPER_LEARNER = LearnerConfig(
    optimistic=False,
    optimism="path",
    greedy_pessimism=0.0,
    share=0.0,
    stage_counts=True,
    cap_q=False,
    bonus="hoeffding",
    bonus_range="horizon",
    net_bounds=False,
    condition_features=False,
    reward_all_steps=True,
)
"""The paper's learner: untried pairs at Q = 0, stage-dependent counts, V capped only, each state
learning alone, the state <v, n, a_p, e, t> without conditions, and every step's engagement as
the reward."""


@dataclass
class Settings:
    policy: str = "static"
    sigma: float = DEFAULT_SIGMA
    optimistic: bool = True
    paper: bool = False
    seed: int = 0
    memory: float = math.inf

    def learner(self) -> LearnerConfig:
        """The learner these settings describe (`paper` first, then sigma, optimism and memory)."""
        from dataclasses import replace

        base = PAPER_LEARNER if self.paper else LearnerConfig()
        optimistic = self.optimistic if not self.paper else base.optimistic
        return replace(base, sigma=self.sigma, optimistic=optimistic, memory=self.memory)


def load_settings(path: str | Path | None) -> Settings:
    """Read a settings file (None: the defaults); one located PlanError for anything wrong.

    The file is read by the project's one located-YAML reader (`pnpy.core.located_yaml`): the
    same limits and located errors as a plan (no tags, merge keys or alias bombs)."""
    settings = Settings()
    if path is None:
        return settings
    root = load_located_file(path, "settings file")
    if root is None:
        return settings
    if not root.is_mapping:
        raise PlanError("a settings file is a mapping of settings", root.loc)
    for key, child in root.value.items():
        where = child.key_loc or child.loc
        if key not in KEYS:
            raise PlanError(f"unknown setting {key!r} (settings are {', '.join(KEYS)})", where)
        value = child.plain()
        if not isinstance(value, KEYS[key]) or (KEYS[key] is int and isinstance(value, bool)):
            raise PlanError(f"setting {key!r} has the wrong type: {value!r}", where)
        if key == "policy" and value not in POLICIES:
            raise PlanError(f"unknown policy {value!r}; choose one of {', '.join(POLICIES)}", where)
        if key == "memory" and not value > 0:
            raise PlanError(f"memory is a number of tours > 0 (leave it out: never forget), got {value!r}", where)
        setattr(settings, key, float(value) if key in ("sigma", "memory") else value)
    return settings
