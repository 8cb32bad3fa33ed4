"""Shared builders for the Petri-net tests: a compact net constructor and a hypothesis strategy."""

from __future__ import annotations

from hypothesis import strategies as st

from pnpy.petri.net import PetriNet


def net_of(places: dict[str, int], arcs: list[tuple], transitions: list[str]) -> PetriNet:
    """A net from {place: initial}, transition ids and arcs (source, target[, weight[, inhibitor]])."""
    net = PetriNet(name="t")
    for p, n in places.items():
        net.add_place(p, n)
    for t in transitions:
        net.add_transition(t)
    for arc in arcs:
        net.add_arc(*arc)
    return net


@st.composite
def random_nets(draw: st.DrawFn) -> PetriNet:
    """Small nets with weights 1-3, inhibitors, self-loops, sources and parallel arcs."""
    n_p = draw(st.integers(1, 6))
    n_t = draw(st.integers(1, 6))
    net = PetriNet(name="random")
    for p in range(n_p):
        net.add_place(f"p{p}", draw(st.integers(0, 3)))
    for t in range(n_t):
        net.add_transition(f"t{t}")
    arcs = draw(st.lists(st.tuples(st.integers(0, n_p - 1), st.integers(0, n_t - 1), st.integers(1, 3),
                                   st.sampled_from(["in", "out", "inhib"])), max_size=4 * n_p + 4))
    for p, t, w, kind in arcs:
        if kind == "out":
            net.add_arc(f"t{t}", f"p{p}", w)
        else:
            net.add_arc(f"p{p}", f"t{t}", w, inhibitor=kind == "inhib")
    return net
