"""What a learning session tells its choice listeners: one `ChoiceMade` per choice among C_s.

`LearningSession.choice_listeners` is a list of callables, empty by default; while it is, no
record is made and a choice costs nothing more. Each listener is called on the executor's thread
with a `ChoiceMade` once the policy in force has chosen: the state, the admissible options C_s,
the policy's name, the option taken and, where the agent was asked (a stage below the horizon),
each option's values as UCBVI weighs them (`UCBVI.explain`: optimistic Q, bonus, visit count).
A listener must be quick (the viewer's is a bounded deque's ``append``) and must not raise.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ChoiceMade", "OptionValue"]


@dataclass(frozen=True, slots=True)
class OptionValue:
    """One option of C_s: its action and, when the agent was asked, what UCBVI weighs."""

    action: str
    q: float | None = None
    """Optimistic Q_h(s, a), as ``act`` compares them (None: the agent was not asked)."""
    bonus: float | None = None
    """The exploration bonus that Q holds (None: an untried pair, or the agent was not asked)."""
    count: float | None = None
    """N(s, a) at stage h (shared evidence at its weight)."""


@dataclass(frozen=True, slots=True)
class ChoiceMade:
    """One choice a session's policy made among the admissible options (see the module docstring)."""

    t: float
    plan: str
    h: int
    state: str | None
    """The MDP state's key (`pnpy.learning.mdp.MdpState.key`); None for the static policy, which
    does not read it (reading it would draw the open step's reward early)."""
    policy: str
    options: tuple[OptionValue, ...]
    """C_s, in action-id order."""
    taken: str

    def to_dict(self) -> dict[str, object]:
        """JSON-ready (the viewer's frames)."""
        return {
            "t": self.t, "plan": self.plan, "h": self.h, "state": self.state, "policy": self.policy, "taken": self.taken,
            "options": [{"action": o.action, "q": o.q, "bonus": o.bonus, "count": o.count} for o in self.options],
        }
