#!/usr/bin/env python3
"""Token-game and reachability speed of pnpy, against SNAKES and py_trees on the same models.

Run `python benchmarks/bench_petri.py` (or `--quick` for a short run). It prints one table:
transitions fired per second by pnpy's `TokenGame` and by SNAKES on the same three nets, the
per-step cost of a token walking a 100-place sequence net against a py_trees `Sequence` of 100
behaviours, and the time to explore >= 100,000 reachable markings. Ratios are printed, never
asserted: timings depend on the machine.

Fairness: pnpy plays PNP's step rule (every enabled transition, in index order, re-checked
before firing). SNAKES is given the very firing sequence pnpy produced and only has to check
and fire each named transition (`modes()` then `fire()`), so it never pays for finding what is
enabled; its rate is an upper bound of what a SNAKES executor would reach.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pnpy.petri.net import PetriNet, TokenGame  # noqa: E402
from pnpy.petri.reachability import explore  # noqa: E402

# -- the nets ------------------------------------------------------------------------------


def sequence_net(n: int = 100) -> PetriNet:
    """A ring of n places and n transitions: one token walks around forever."""
    net = PetriNet(name=f"sequence{n}")
    for i in range(n):
        net.add_place(f"s{i}", 1 if i == 0 else 0)
    for i in range(n):
        net.add_transition(f"t{i}")
        net.add_arc(f"s{i}", f"t{i}")
        net.add_arc(f"t{i}", f"s{(i + 1) % n}")
    return net


def fork_join_net(branches: int = 200) -> PetriNet:
    """start -> fork -> `branches` parallel one-step branches -> join -> start, forever."""
    net = PetriNet(name=f"forkjoin{branches}")
    net.add_place("start", 1)
    net.add_transition("fork")
    net.add_transition("join")
    net.add_arc("start", "fork")
    net.add_arc("join", "start")
    for i in range(branches):
        net.add_place(f"a{i}")
        net.add_place(f"b{i}")
        net.add_transition(f"step{i}")
        net.add_arc("fork", f"a{i}")
        net.add_arc(f"a{i}", f"step{i}")
        net.add_arc(f"step{i}", f"b{i}")
        net.add_arc(f"b{i}", "join")
    return net


def random_net(n_transitions: int = 10_000, seed: int = 7) -> PetriNet:
    """A random token-conserving net that never dies.

    A ring of 1-in/1-out transitions through every place keeps every token movable; the other
    transitions take 1-3 random inputs (some of weight 2, a few with an inhibitor) and give
    the same number of tokens back to random places, so the token count never changes.
    """
    rng = random.Random(seed)
    n_places = n_transitions // 3
    net = PetriNet(name=f"random{n_transitions}")
    for p in range(n_places):
        net.add_place(f"p{p}")
    for _ in range(n_places // 3):
        net.initial[rng.randrange(n_places)] += 1
    for p in range(n_places):
        net.add_transition(f"r{p}")
        net.add_arc(f"p{p}", f"r{p}")
        net.add_arc(f"r{p}", f"p{(p + 1) % n_places}")
    for t in range(n_transitions - n_places):
        tid = f"x{t}"
        net.add_transition(tid)
        tokens = 0
        for p in rng.sample(range(n_places), rng.randint(1, 3)):
            w = 2 if rng.random() < 0.1 else 1
            tokens += w
            net.add_arc(f"p{p}", tid, w)
        outs = [rng.randrange(n_places) for _ in range(tokens)]
        for p in set(outs):
            net.add_arc(tid, f"p{p}", outs.count(p))
        if rng.random() < 0.05:
            net.add_arc(f"p{rng.randrange(n_places)}", tid, rng.randint(1, 3), inhibitor=True)
    return net


def cycles_net(lengths: tuple[int, ...]) -> PetriNet:
    """Independent token rings; the reachable markings are the product of the ring lengths."""
    net = PetriNet(name="cycles")
    for c, n in enumerate(lengths):
        for i in range(n):
            net.add_place(f"c{c}_{i}", 1 if i == 0 else 0)
        for i in range(n):
            net.add_transition(f"c{c}_t{i}")
            net.add_arc(f"c{c}_{i}", f"c{c}_t{i}")
            net.add_arc(f"c{c}_t{i}", f"c{c}_{(i + 1) % n}")
    return net


def parallel_net(branches: int, length: int) -> PetriNet:
    """A PNP-like plan: fork into `branches` sequences of `length` steps, then join.

    Forks create tokens, so this net is not token-conserving: the unboundedness check runs.
    """
    net = PetriNet(name="parallel")
    net.add_place("init", 1)
    net.add_place("goal")
    net.add_transition("fork")
    net.add_transition("join")
    net.add_arc("init", "fork")
    net.add_arc("join", "goal")
    for b in range(branches):
        for i in range(length + 1):
            net.add_place(f"b{b}_{i}")
        net.add_arc("fork", f"b{b}_0")
        for i in range(length):
            net.add_transition(f"b{b}_t{i}")
            net.add_arc(f"b{b}_{i}", f"b{b}_t{i}")
            net.add_arc(f"b{b}_t{i}", f"b{b}_{i + 1}")
        net.add_arc(f"b{b}_{length}", "join")
    return net


# -- drivers ---------------------------------------------------------------------------------


def pnpy_run(net: PetriNet, n_fire: int, record: bool = False) -> tuple[float, list[int]]:
    """Play PNP steps until `n_fire` firings; returns (seconds, fired sequence if recorded)."""
    game = TokenGame(net)
    fired: list[int] = []
    count = 0
    t0 = time.perf_counter()
    while count < n_fire:
        step = game.enabled()
        if not step:
            raise RuntimeError(f"{net.name}: dead after {count} firings")
        for t in step:
            if game.is_enabled(t):
                game.fire(t)
                count += 1
                if record:
                    fired.append(t)
    return time.perf_counter() - t0, fired


def snakes_net(net: PetriNet):  # noqa: ANN201 (a snakes.nets.PetriNet; snakes is untyped)
    """The same net in SNAKES, with black tokens; weights as MultiArcs, inhibitors as Inhibitor."""
    import snakes.plugins  # noqa: F401  (the benchmark's required import path)
    from snakes.nets import Inhibitor, MultiArc, Place, Transition, Value, dot
    from snakes.nets import PetriNet as SPetriNet

    def label(w: int):  # noqa: ANN202
        return Value(dot) if w == 1 else MultiArc([Value(dot)] * w)

    s = SPetriNet(net.name)
    for pid, n in zip(net.place_ids, net.initial):
        s.add_place(Place(pid, [dot] * n))
    idx = net.index
    for t, tid in enumerate(net.transition_ids):
        s.add_transition(Transition(tid))
        for p, w in idx.pre[t]:
            s.add_input(net.place_ids[p], tid, label(w))
        for p, w in idx.inhib[t]:
            s.add_input(net.place_ids[p], tid, Inhibitor(label(w)))
        for p, w in idx.post[t]:
            s.add_output(net.place_ids[p], tid, label(w))
    return s


def snakes_replay(net: PetriNet, sequence: list[int]) -> float:
    """Seconds SNAKES takes to check and fire `sequence` (transition indices of `net`)."""
    s = snakes_net(net)
    trans = [s.transition(tid) for tid in net.transition_ids]
    t0 = time.perf_counter()
    for t in sequence:
        tr = trans[t]
        modes = tr.modes()
        if not modes:
            raise RuntimeError(f"SNAKES: {net.transition_ids[t]} not enabled")
        tr.fire(modes[0])
    return time.perf_counter() - t0


def py_trees_tick(n_children: int, n_ticks: int) -> float:
    """Seconds per behaviour tick of a memory Sequence of `n_children` Success behaviours."""
    import py_trees

    root = py_trees.composites.Sequence(
        name="seq", memory=True, children=[py_trees.behaviours.Success(name=f"b{i}") for i in range(n_children)]
    )
    root.setup_with_descendants()
    t0 = time.perf_counter()
    for _ in range(n_ticks):
        root.tick_once()
    elapsed = time.perf_counter() - t0
    if root.status != py_trees.common.Status.SUCCESS:
        raise RuntimeError("py_trees sequence did not succeed")
    return elapsed / (n_ticks * n_children)


def best_of(repeat: int, fn: Callable[[], float]) -> float:
    """The smallest of `repeat` timings (least disturbed by the machine)."""
    return min(fn() for _ in range(repeat))


# -- main --------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer firings and repeats (a smoke run)")
    ap.add_argument("--no-snakes", action="store_true", help="skip SNAKES")
    ap.add_argument("--no-py-trees", action="store_true", help="skip py_trees")
    ap.add_argument("--no-reach", action="store_true", help="skip reachability")
    args = ap.parse_args(argv)
    n_fire = 20_000 if args.quick else 200_000
    n_snakes = 2_000 if args.quick else 20_000
    repeat = 1 if args.quick else 3

    rows: list[tuple[str, str, str, str]] = []
    for label, net in (
        ("(a) sequence, 100 transitions", sequence_net(100)),
        ("(b) fork/join, 200 branches", fork_join_net(200)),
        ("(c) random, 10,000 transitions", random_net(10_000)),
    ):
        seconds = best_of(repeat, lambda: pnpy_run(net, n_fire)[0])  # noqa: B023  (called in this iteration)
        rate = n_fire / seconds
        snakes_cell, ratio_cell = "-", "-"
        if not args.no_snakes:
            _, seq = pnpy_run(net, n_snakes, record=True)
            s_rate = n_snakes / best_of(repeat, lambda: snakes_replay(net, seq))  # noqa: B023  (called in this iteration)
            snakes_cell, ratio_cell = f"{s_rate:,.0f}", f"{rate / s_rate:,.1f}x"
        rows.append((label, f"{rate:,.0f}", snakes_cell, ratio_cell))

    print(f"\nTransitions fired per second (best of {repeat}; SNAKES replays pnpy's sequence)")
    print(f"{'net':34} {'pnpy':>12} {'SNAKES':>12} {'ratio':>9}")
    for r in rows:
        print(f"{r[0]:34} {r[1]:>12} {r[2]:>12} {r[3]:>9}")

    if not args.no_py_trees:
        seq = sequence_net(100)
        pn = best_of(repeat, lambda: pnpy_run(seq, n_fire)[0]) / n_fire
        ticks = 200 if args.quick else 2_000
        pt = best_of(repeat, lambda: py_trees_tick(100, ticks))
        print("\nPer-step cost: one firing of a 100-place sequence net vs one py_trees behaviour tick")
        print(f"{'pnpy firing':34} {pn * 1e6:>10.3f} us")
        print(f"{'py_trees tick (Sequence of 100)':34} {pt * 1e6:>10.3f} us")
        print(f"{'ratio (py_trees / pnpy)':34} {pt / pn:>10.1f}x")

    if not args.no_reach:
        print("\nReachability (explore)")
        print(f"{'net':34} {'markings':>10} {'edges':>10} {'seconds':>9} {'complete':>9}")
        cases = [("cycles 10x10x10x10x10", cycles_net((10, 10, 10, 10, 10))),
                 ("parallel plan 5 x 10 steps", parallel_net(5, 10))]
        if args.quick:
            cases = [("cycles 10x10x10x10", cycles_net((10, 10, 10, 10))),
                     ("parallel plan 4 x 10 steps", parallel_net(4, 10))]
        for label, net in cases:
            t0 = time.perf_counter()
            r = explore(net, max_markings=1_000_000)
            dt = time.perf_counter() - t0
            print(f"{label:34} {len(r.markings):>10,} {r.n_edges:>10,} {dt:>9.2f} {str(r.complete):>9}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
