"""From plans to the decision structure of an MDP: which action can start next, where.

The learning layer's MDP steps are the starts of the deployment's learnable actions A (the
options of the plans' choice points). Which action may come next in a marking is read off
the net's reachability graph (guards ignored, so it is what the *net* allows): from marking
m, `next(m)` is the set of actions of A whose start can be the first start of an action of A
on some path from m. The admissible actions C_s of a state are `next` of the marking the
state was observed in, so they follow the net and its at-most-once places, never a
hand-written table.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from pnpy.core.plan import Plan
from pnpy.petri.reachability import Reachability, explore


def starts_of(plan: Plan, actions: set[str]) -> dict[int, str]:
    """Transition index -> the learnable action it starts (first one in call order).

    A choice point's option that is learnable but starts no action of its own name (`{option:
    loud, do: [report]}`) is started by its option transition: the option is the action.
    """
    out: dict[int, str] = {}
    for tr in plan.transitions:
        for call in tr.calls:
            if call.kind == "start" and call.action in actions:
                out[tr.index] = call.action
                break
    return {**option_starts(plan, actions, set(out.values())), **out}


def option_starts(plan: Plan, actions: set[str], started: set[str] | None = None) -> dict[int, str]:
    """Option transition -> its option, for learnable options no transition starts as an action."""
    if started is None:
        started = {c.action for tr in plan.transitions for c in tr.calls if c.kind == "start"}
    out: dict[int, str] = {}
    for cp in plan.choice_points:
        for option, transitions in cp.options.items():
            if option in actions and option not in started:
                for t in transitions:
                    out[t] = option
    return out


@dataclass
class ActionGraph:
    """The reachability graph of one plan, read as "which learnable action starts next"."""

    plan: Plan
    actions: tuple[str, ...]
    reach: Reachability
    start_of: dict[int, str]
    next_actions: list[frozenset[str]]
    """Per reachable marking (by index): the actions of A that can start next."""
    entered_by: dict[int, set[str]] = field(default_factory=dict)
    """Marking index -> the actions whose start transition leads into it."""

    def next_from(self, marking: Sequence[int]) -> frozenset[str]:
        """`next` of any reachable marking (empty for markings the analysis never saw)."""
        i = self.reach.index_of(tuple(marking))
        return self.next_actions[i] if i is not None else frozenset()


def action_graph(plan: Plan, actions: set[str] | tuple[str, ...], max_markings: int = 200_000) -> ActionGraph:
    """Explore `plan` and compute `next(m)` for every reachable marking (a fixpoint)."""
    reach = explore(plan.net, max_markings=max_markings)
    if not reach.complete:
        raise ValueError(f"plan {plan.name}: reachability incomplete ({reach.message})")
    action_set = set(actions)
    start_of = starts_of(plan, action_set)
    n = len(reach.markings)
    succ: list[list[tuple[int, int]]] = [reach.successors(i) for i in range(n)]
    preds: list[list[int]] = [[] for _ in range(n)]
    nxt: list[set[str]] = [set() for _ in range(n)]
    entered: dict[int, set[str]] = defaultdict(set)
    work: list[int] = []
    for i in range(n):
        for t, j in succ[i]:
            if t in start_of:
                nxt[i].add(start_of[t])
                entered[j].add(start_of[t])
            else:
                preds[j].append(i)
        if nxt[i]:
            work.append(i)
    # Propagate backwards along edges that start no learnable action.
    while work:
        j = work.pop()
        for i in preds[j]:
            before = len(nxt[i])
            nxt[i] |= nxt[j]
            if len(nxt[i]) != before:
                work.append(i)
    return ActionGraph(plan, tuple(actions), reach, start_of, [frozenset(s) for s in nxt], dict(entered))


@dataclass
class Successors:
    """One row of the successor table: what may follow action `action`."""

    action: str
    always: set[str] = field(default_factory=set)
    conditional: set[str] = field(default_factory=set)
    """Successors that are possible after `action` only in some markings (e.g. not yet done)."""
    plans: dict[str, set[str]] = field(default_factory=dict)
    """Successor -> the plans in which it can follow `action`."""

    @property
    def all(self) -> set[str]:
        return self.always | self.conditional


def successor_table(graphs: list[ActionGraph]) -> dict[str, Successors]:
    """For each learnable action, the actions that can start next after it, over all plans.

    A successor is *conditional* when some marking entered by starting the action does not
    allow it (in Table I of the paper: the grey entries, available only while not yet done).
    """
    table: dict[str, Successors] = {}
    for g in graphs:
        per_action: dict[str, list[frozenset[str]]] = defaultdict(list)
        for j, acts in g.entered_by.items():
            for a in acts:
                per_action[a].append(g.next_actions[j])
        for a, sets in per_action.items():
            row = table.setdefault(a, Successors(a))
            union = frozenset().union(*sets)
            inter = frozenset(union).intersection(*sets) if sets else frozenset()
            for b in union:
                row.plans.setdefault(b, set()).add(g.plan.name)
                if b in inter and b not in row.conditional:
                    row.always.add(b)
                else:
                    row.always.discard(b)
                    row.conditional.add(b)
    return table


def horizon(graph: ActionGraph) -> int:
    """The longest chain of learnable-action starts in one run of the plan.

    Cycles of the reachability graph (an idle loop, a retry) are collapsed: a strongly
    connected component counts once if any start happens inside it, so a plan with loops
    still gets a finite horizon (override it where a loop should count more).
    """
    comp, most, _ = _longest_weighted(graph, lambda t: 1.0 if t in graph.start_of else 0.0, loop=1.0)
    return int(most[comp[0]]) if comp else 0


def _longest_weighted(
    graph: ActionGraph, weight: Callable[[int], float], loop: float
) -> tuple[list[int], list[float], list[list[tuple[int, int]]]]:
    """Per reachable marking its strongly connected component, per component the largest total
    `weight` of transitions on a path from it, on the graph with its cycles collapsed (a
    component with a weighted transition inside counts `loop` once: 1, a loop counts once; inf,
    nothing bounds it), and the graph's successor lists."""
    reach = graph.reach
    n = len(reach.markings)
    succ = [reach.successors(i) for i in range(n)]
    comp = _scc([[j for _, j in s] for s in succ])
    n_c = max(comp) + 1 if comp else 0
    inner = [0.0] * n_c
    edges: dict[int, dict[int, float]] = defaultdict(dict)
    for i in range(n):
        for t, j in succ[i]:
            w = weight(t)
            ci, cj = comp[i], comp[j]
            if ci == cj:
                inner[ci] = max(inner[ci], loop if w else 0.0)
            else:
                edges[ci][cj] = max(edges[ci].get(cj, 0.0), w)
    most = [0.0] * n_c
    for c in range(n_c):  # Tarjan numbers components in reverse topological order: successors first
        most[c] = inner[c] + max((w + most[d] for d, w in edges.get(c, {}).items()), default=0.0)
    return comp, most, succ


def return_bounds(graph: ActionGraph, paid: set[str] | frozenset[str]) -> list[dict[str, float]]:
    """Per reachable marking m and action a of next(m): the most rewarded starts (actions in
    `paid`) a run can still make when a is the next learnable action, a's own start included.

    With rewards in [0, 1] paid only at those starts, this bounds the return of choosing a in
    m; it is infinite where a cycle of the reachability graph holds a rewarded start (nothing
    is bounded there but the horizon). Computed on the graph with its strongly connected
    components collapsed, then propagated backwards along the edges that start no learnable
    action, like `next`.
    """
    comp, most, succ = _longest_weighted(graph, lambda t: 1.0 if graph.start_of.get(t) in paid else 0.0, loop=math.inf)
    n = len(succ)
    bound: list[dict[str, float]] = [{} for _ in range(n)]
    preds: list[list[int]] = [[] for _ in range(n)]
    work: list[int] = []
    for i in range(n):
        for t, j in succ[i]:
            a = graph.start_of.get(t)
            if a is None:
                preds[j].append(i)
                continue
            value = (1.0 if a in paid else 0.0) + most[comp[j]]
            if value > bound[i].get(a, -1.0):
                bound[i][a] = value
        if bound[i]:
            work.append(i)
    while work:
        j = work.pop()
        for i in preds[j]:
            changed = False
            for a, value in bound[j].items():
                if value > bound[i].get(a, -1.0):
                    bound[i][a] = value
                    changed = True
            if changed:
                work.append(i)
    return bound


def _scc(adj: list[list[int]]) -> list[int]:
    """Tarjan's strongly connected components (iterative); ids in reverse topological order."""
    n = len(adj)
    index = [-1] * n
    low = [0] * n
    on_stack = [False] * n
    comp = [-1] * n
    stack: list[int] = []
    counter = 0
    n_comp = 0
    for root in range(n):
        if index[root] != -1:
            continue
        work = [(root, 0)]
        while work:
            v, k = work.pop()
            if k == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on_stack[v] = True
            if k < len(adj[v]):
                work.append((v, k + 1))
                w = adj[v][k]
                if index[w] == -1:
                    work.append((w, 0))
                elif on_stack[w]:
                    low[v] = min(low[v], index[w])
                continue
            if low[v] == index[v]:
                while True:
                    w = stack.pop()
                    on_stack[w] = False
                    comp[w] = n_comp
                    if w == v:
                        break
                n_comp += 1
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])
    return comp
