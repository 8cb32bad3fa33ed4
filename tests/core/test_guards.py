"""Tests of the guard language: parsing, canonical printing, evaluation, errors."""

from __future__ import annotations

import copy
import itertools
import pickle
import random
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator
from dataclasses import FrozenInstanceError

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pnpy.core.guards import (
    ATOM_PATTERN,
    FALSE,
    MAX_DEPTH,
    RESERVED_WORDS,
    TRUE,
    And,
    Atom,
    Const,
    Guard,
    GuardSyntaxError,
    Not,
    Or,
    all_of,
    any_of,
    internal_condition,
    is_atom,
    parse_guard,
)
from tests.helpers import SHARED_PNP

a, b, c, d = Atom("a"), Atom("b"), Atom("c"), Atom("d")

# --------------------------------------------------------------------------- valid guards

VALID: list[tuple[str, str]] = [
    # the empty guard
    ("", ""),
    ("[]", ""),
    ("   ", ""),
    ("[  ]", ""),
    # atoms, including the unusual characters of the atom alphabet
    ("a", "a"),
    ("[a]", "a"),
    ("  a\t", "a"),
    ("obstacle", "obstacle"),
    ("X.finished", "X.finished"),
    ("robot_0#pathLeft.failed", "robot_0#pathLeft.failed"),
    ("a-b", "a-b"),
    ("x>3", "x>3"),
    ("x<3", "x<3"),
    ("pos<1,2>", "pos<1,2>"),
    ("set{a,b}", "set{a,b}"),
    ('say"hi"', 'say"hi"'),
    ("a+b^c/d@e", "a+b^c/d@e"),
    ("timed_out", "timed_out"),
    ("X_true", "X_true"),
    ("a.b.c", "a.b.c"),
    # words that merely start with a keyword are atoms
    ("nota", "nota"),
    ("android", "android"),
    ("order", "order"),
    ("notary and orchid", "(and notary orchid)"),
    ("truest", "truest"),
    ("falsehood", "falsehood"),
    # upstream prefix form
    ("(not a)", "(not a)"),
    ("not a", "(not a)"),
    ("[not a]", "(not a)"),
    ("NOT a", "(not a)"),
    ("(and a b)", "(and a b)"),
    ("and a b", "(and a b)"),
    ("AND a b", "(and a b)"),
    ("And a b", "(and a b)"),
    ("(or a b c d)", "(or a b c d)"),
    ("or a b", "(or a b)"),
    ("(and personhere (not closetotarget))", "(and personhere (not closetotarget))"),
    ("(AND a (OR b c))", "(and a (or b c))"),
    ("(and (or a b) (not (and c d)))", "(and (or a b) (not (and c d)))"),
    ("(and  a\n\tb )", "(and a b)"),
    ("((and a b))", "(and a b)"),
    ("(not (not a))", "(not (not a))"),
    # pnpy extension: symbols
    ("!a", "(not a)"),
    ("! a", "(not a)"),
    ("!!a", "(not (not a))"),
    ("a && b", "(and a b)"),
    ("a&&b", "(and a b)"),
    ("a || b", "(or a b)"),
    ("a||b&&c", "(or a (and b c))"),
    ("!a&&!b", "(and (not a) (not b))"),
    ("x>3&&y<2", "(and x>3 y<2)"),
    # pnpy extension: infix words, precedence not > and > or
    ("a and b", "(and a b)"),
    ("a AND b", "(and a b)"),
    ("a or b", "(or a b)"),
    ("a and b or c", "(or (and a b) c)"),
    ("a or b and c", "(or a (and b c))"),
    ("not a and b", "(and (not a) b)"),
    ("not a or not b", "(or (not a) (not b))"),
    ("not (a and b)", "(not (and a b))"),
    ("not(a)", "(not a)"),
    ("a and not b", "(and a (not b))"),
    ("not not a", "(not (not a))"),
    ("not !a", "(not (not a))"),
    ("a and b and c", "(and a b c)"),
    ("a && b and c", "(and a b c)"),
    ("a or b || c", "(or a b c)"),
    ("(a and b) and c", "(and (and a b) c)"),
    ("a and (b and c)", "(and a (and b c))"),
    ("(a or b) and c", "(and (or a b) c)"),
    ("(a)", "a"),
    ("((a))", "a"),
    ("(a and b)", "(and a b)"),
    ("(not a and b)", "(and (not a) b)"),
    ("(not a)", "(not a)"),
    # prefix and infix mixed
    ("(and a b) or c", "(or (and a b) c)"),
    ("c || (or a b)", "(or c (or a b))"),
    ("(and (a or b) c)", "(and (or a b) c)"),
    ("(and not a b)", "(and (not a) b)"),
    ("(and !a !b)", "(and (not a) (not b))"),
    ("and !a (b || c)", "(and (not a) (or b c))"),
    # literals (pnpy extension; reserved words)
    ("true", ""),
    ("TRUE", ""),
    ("[true]", ""),
    ("false", "false"),
    ("False", "false"),
    ("(and a true)", "(and a true)"),
    ("a or false", "(or a false)"),
    ("not true", "(not true)"),
]


@pytest.mark.parametrize("text,canonical", VALID)
def test_valid_guards_print_canonically(text: str, canonical: str) -> None:
    """Every accepted form prints as upstream's prefix form, which parses back the same."""
    guard = parse_guard(text)
    assert str(guard) == canonical
    assert parse_guard(canonical) == guard
    assert parse_guard(str(guard)) == guard


def test_prefix_and_infix_forms_give_the_same_tree() -> None:
    """The two notations are the same language: equal trees, not just equal truth tables."""
    expected = And((a, Not(b)))
    for text in ["(and a (not b))", "and a (not b)", "a and not b", "a && !b", "(a && !b)",
                 "AND a !b", "(and a not b)"]:
        assert parse_guard(text) == expected, text
    assert parse_guard("(or a b)") == parse_guard("(a or b)") == Or((a, b))
    assert parse_guard("not a") == parse_guard("(not a)") == parse_guard("!a") == Not(a)


def test_tree_shapes() -> None:
    """Infix chains are n-ary; brackets keep their own node; constants are the singletons."""
    assert parse_guard("a and b and c") == And((a, b, c))
    assert parse_guard("(a and b) and c") == And((And((a, b)), c))
    assert parse_guard("a or b and c or d") == Or((a, And((b, c)), d))
    assert parse_guard("") is TRUE
    assert parse_guard("[]") is TRUE
    assert parse_guard("true") is TRUE
    assert parse_guard("false") is FALSE
    assert parse_guard("X.finished") == Atom("X.finished")


# --------------------------------------------------------------------------- the corpus

_GUARD_IN_LABEL = re.compile(r"\[([^\[\]]*)\]")
_ER_COND = re.compile(r"\*if\*\s*(.*?)\s*\*during\*")


def _corpus_guards() -> list[tuple[str, str]]:
    """(where, guard text) of every transition guard and execution-rule condition shared."""
    found: list[tuple[str, str]] = []
    for path in sorted(SHARED_PNP.rglob("*.pnml")):
        root = ET.parse(path).getroot()
        for tr in root.iter("transition"):
            value = tr.find("name/value")
            if value is None or value.text is None:
                continue
            for m in _GUARD_IN_LABEL.finditer(value.text):
                found.append((f"{path.name}:{tr.get('id')}", m.group(1)))
    for path in sorted(SHARED_PNP.rglob("*.er")):
        for line in path.read_text().splitlines():
            m = _ER_COND.search(line.lstrip("#"))
            if m:
                found.append((path.name, m.group(1)))
    return found


@pytest.mark.skipif(not SHARED_PNP.is_dir(), reason="compatibility corpus ../shared/pnp absent")
def test_every_guard_of_the_corpus_parses() -> None:
    """All guards of upstream's plans and rule files parse, and print back to a fixed point."""
    guards = _corpus_guards()
    assert len(guards) >= 20, "the corpus should hold a few dozen guards"
    failures = []
    for where, text in guards:
        try:
            guard = parse_guard(text)
        except GuardSyntaxError as err:
            failures.append(f"{where}: [{text}] {err}")
            continue
        assert parse_guard(str(guard)) == guard
    assert not failures, "\n".join(failures)
    texts = {text for _, text in guards}
    assert "(and personhere (not closetotarget))" in texts
    assert parse_guard("not obstacle") == Not(Atom("obstacle"))


# --------------------------------------------------------------------------- errors

ERRORS: list[tuple[str, int, str]] = [
    # brackets
    ("(a", 1, "never closed"),
    ("((a)", 1, "never closed"),
    ("a && (b", 6, "never closed"),
    ("(", 1, "never closed"),
    ("a)", 2, "no matching '('"),
    ("(a))", 4, "no matching '('"),
    (")", 1, "no matching '('"),
    ("and a b)", 8, "no matching '('"),
    ("()", 1, "empty brackets"),
    ("a and ()", 7, "empty brackets"),
    ("[a", 1, "'[' is never closed"),
    ("[", 1, "'[' is never closed"),
    ("a]", 2, "']' cannot appear"),
    ("a [b]", 3, "'['"),
    ("[a] [b]", 3, "']'"),
    # operand counts
    ("(and a)", 2, "at least two operands, found 1"),
    ("(and)", 2, "at least two operands, found 0"),
    ("(or a)", 2, "at least two operands, found 1"),
    ("and a", 1, "at least two operands"),
    ("OR", 1, "at least two operands"),
    ("(not a b)", 8, "exactly one operand"),
    ("!a b", 4, "exactly one operand"),
    # unknown operators and missing connectives
    ("(xor a b)", 2, "unknown operator 'xor'"),
    ("(XOR a b)", 2, "unknown operator 'XOR'"),
    ("xor a b", 1, "unknown operator 'xor'"),
    ("(implies (a) b)", 2, "unknown operator 'implies'"),
    ("a b", 1, "missing after 'a'"),
    ("a and b c", 9, "found atom 'c'"),
    ("(a and b c)", 10, "expected 'and', 'or' or ')'"),
    ("true a", 6, "found atom 'a'"),
    # mixing infix into prefix forms
    ("(and a b or c)", 10, "its own brackets"),
    ("(and a || b)", 8, "cannot be mixed"),
    # empty operands
    ("a &&", 3, "missing operand after '&&'"),
    ("a ||", 3, "missing operand after '||'"),
    ("a and", 3, "missing operand after 'and'"),
    ("a or  ", 3, "missing operand after 'or'"),
    ("not", 1, "missing operand after 'not'"),
    ("!", 1, "missing operand after '!'"),
    ("&& a", 1, "'&&' needs an operand on its left"),
    ("(|| a)", 2, "'||' needs an operand on its left"),
    ("a && || b", 6, "missing operand between '&&' and '||'"),
    ("a and or b c", 7, "missing operand between 'and' and 'or'"),
    ("(a && )", 7, "missing operand between '&&' and ')'"),
    ("[a &&]", 4, "missing operand after '&&'"),
    # characters
    ("a $ b", 3, "'$' is not allowed"),
    ("a=b", 2, "'=' is not allowed"),
    ("caf\u00e9", 4, "is not allowed"),
    ("a & b", 3, "'&&'"),
    ("a | b", 3, "'||'"),
    ("3a", 1, "must start with a letter"),
    ("_a", 1, "must start with a letter"),
    ("a and -b", 7, "must start with a letter"),
    ("a!", 1, "missing after 'a'"),
    ("a and b !c", 9, "found '!'"),
    # nesting limit
    ("(" * (MAX_DEPTH + 1) + "a" + ")" * (MAX_DEPTH + 1), MAX_DEPTH + 1, "levels deep"),
    ("!" * (MAX_DEPTH + 1) + "a", MAX_DEPTH + 1, "levels deep"),
]


@pytest.mark.parametrize("text,column,fragment", ERRORS)
def test_syntax_errors_say_where_and_why(text: str, column: int, fragment: str) -> None:
    """Each malformed guard raises GuardSyntaxError at the right 1-based column."""
    with pytest.raises(GuardSyntaxError) as info:
        parse_guard(text)
    err = info.value
    assert err.column == column, str(err)
    assert fragment in err.message, str(err)
    assert err.text == text
    assert str(err) == f"col {column}: {err.message}"
    assert isinstance(err, ValueError)


def test_nesting_up_to_the_limit_parses() -> None:
    """MAX_DEPTH levels are fine; only beyond it is an error."""
    guard = parse_guard("(" * MAX_DEPTH + "a" + ")" * MAX_DEPTH)
    assert guard == a
    guard = parse_guard("!" * MAX_DEPTH + "a")
    assert guard.evaluate(lambda name: True) is (MAX_DEPTH % 2 == 0)


def test_error_pointer_and_pickling() -> None:
    """The caret sits under the column; the error survives pickling (multiprocessing)."""
    with pytest.raises(GuardSyntaxError) as info:
        parse_guard("a &&\tb c")
    err = info.value
    assert err.pointer() == "a && b c\n       ^"
    clone = pickle.loads(pickle.dumps(err))
    assert (clone.message, clone.column, clone.text) == (err.message, err.column, err.text)
    assert str(clone) == str(err)


def test_parse_guard_rejects_non_text() -> None:
    """A guard is text; anything else is a programming error, not a syntax error."""
    with pytest.raises(TypeError):
        parse_guard(None)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- the tree


def test_nodes_are_immutable_hashable_and_picklable() -> None:
    """Guards can be shared, used as keys, and shipped to other processes."""
    guard = parse_guard("(and a (or b (not c)))")
    with pytest.raises(FrozenInstanceError):
        guard.items = ()  # type: ignore[misc]
    with pytest.raises(FrozenInstanceError):
        a.name = "z"  # type: ignore[misc]
    assert {guard: 1}[parse_guard("a && (b || !c)")] == 1
    guard.compile()
    clone = pickle.loads(pickle.dumps(guard))
    assert clone == guard
    assert clone.evaluate(lambda n: n == "a") is True
    assert copy.deepcopy(guard) == guard


def test_constructors_validate() -> None:
    """Trees built by hand obey the same rules as parsed ones, so they print re-parseably
    (names of PNML input, which need not start with a letter, included)."""
    for bad in ["", "and", "NOT", "True", "a b", "a(b)", "a!", "a&&b", "[a]"]:
        with pytest.raises(ValueError):
            Atom(bad)
        assert not is_atom(bad)
    for pnml_only in ["3a", "_a", "caf\u00e9", "5.finished"]:
        assert Atom(pnml_only).name == pnml_only and not is_atom(pnml_only)
        assert parse_guard(str(Atom(pnml_only)), any_names=True) == Atom(pnml_only)
    for word in RESERVED_WORDS:
        assert not is_atom(word) and not is_atom(word.upper())
    assert is_atom("x>3") and is_atom("robot_0#pathLeft.finished")
    assert re.fullmatch(ATOM_PATTERN, "timed_out")
    with pytest.raises(ValueError):
        And((a,))
    with pytest.raises(ValueError):
        Or(())
    with pytest.raises(TypeError):
        And((a, "b"))  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        Not("a")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        Const(1)  # type: ignore[arg-type]
    assert And([a, b]).items == (a, b)


def test_atoms() -> None:
    """atoms() lists every atom once; constants have none."""
    assert parse_guard("(and a (or b (not a)) X.finished)").atoms() == {"a", "b", "X.finished"}
    assert TRUE.atoms() == frozenset() and parse_guard("true or false").atoms() == frozenset()
    assert isinstance(a.atoms(), frozenset)


def test_all_of_and_any_of() -> None:
    """n-ary helpers collapse the degenerate cases instead of building invalid nodes."""
    assert all_of([]) is TRUE
    assert all_of([a]) == a
    assert all_of([TRUE, a, TRUE]) == a
    assert all_of([a, b, c]) == And((a, b, c))
    assert any_of([]) is FALSE
    assert any_of([FALSE, b]) == b
    assert any_of(iter([a, b])) == Or((a, b))


def test_constants_print() -> None:
    """TRUE alone is the empty guard; inside a formula the literals are spelled out."""
    assert str(TRUE) == "" and str(FALSE) == "false"
    assert str(And((TRUE, FALSE))) == "(and true false)"
    assert str(Not(TRUE)) == "(not true)"


# --------------------------------------------------------------------------- internal


@pytest.mark.parametrize(
    "atom,expected",
    [
        ("X.finished", ("X", "finished")),
        ("X.failed", ("X", "failed")),
        ("X.running", ("X", "running")),
        ("goto_printer.finished", ("goto_printer", "finished")),
        ("robot_0#pathLeft.failed", ("robot_0#pathLeft", "failed")),
        ("X.started", None),
        ("X.Finished", None),
        ("X.finished.now", None),
        ("a.b.finished", None),
        ("finished", None),
        (".finished", None),
        ("X.", None),
        ("X", None),
        ("obstacle", None),
    ],
)
def test_internal_condition(atom: str, expected: tuple[str, str] | None) -> None:
    """Exactly one dot and a known suffix make an internal condition of the executable."""
    assert internal_condition(atom) == expected


# --------------------------------------------------------------------------- evaluation


def _world(**values: bool | None) -> Callable[[str], bool | None]:
    """A value_of over keyword values; atoms not given are unknown."""
    return lambda name: values.get(name)


TRUTH: list[tuple[str, dict[str, bool | None], bool | None]] = [
    ("", {}, True),
    ("true", {}, True),
    ("false", {}, False),
    ("a", {"a": True}, True),
    ("a", {"a": False}, False),
    ("a", {}, None),
    ("not a", {"a": True}, False),
    ("not a", {"a": False}, True),
    ("not a", {}, None),
    ("a and b", {"a": True, "b": True}, True),
    ("a and b", {"a": True, "b": False}, False),
    ("a and b", {"a": False, "b": True}, False),
    ("a and b", {"a": False, "b": False}, False),
    ("a and b", {"a": True}, None),
    ("a and b", {"b": False}, False),
    ("a and b", {}, None),
    ("a or b", {"a": False, "b": False}, False),
    ("a or b", {"a": False, "b": True}, True),
    ("a or b", {"a": True, "b": False}, True),
    ("a or b", {"b": True}, True),
    ("a or b", {"a": False}, None),
    ("(and a b c)", {"a": True, "b": True, "c": True}, True),
    ("(and a b c)", {"a": True, "c": True}, None),
    ("(and a b c)", {"a": True, "c": False}, False),
    ("(or a b c)", {"a": False, "c": False}, None),
    ("(or a b c)", {"c": True}, True),
    ("(or a b c)", {"a": False, "b": False, "c": False}, False),
    ("a or not a", {}, None),  # Kleene: no law of excluded middle
    ("a and true", {"a": True}, True),
    ("a or false", {}, None),
]


@pytest.mark.parametrize("text,values,expected", TRUTH)
def test_truth_table(text: str, values: dict[str, bool | None], expected: bool | None) -> None:
    """Kleene three-valued results; a guard holds only when definitely true."""
    guard = parse_guard(text)
    value_of = _world(**values)
    assert guard.evaluate3(value_of) is expected
    assert guard.evaluate(value_of) is (expected is True)
    assert guard.compile()(value_of) is (expected is True)
    assert guard.compile3()(value_of) is expected


def test_unknown_negation_does_not_hold() -> None:
    """[not obstacle] must not fire while the obstacle sensor has not reported."""
    guard = parse_guard("not obstacle")
    assert guard.evaluate(lambda n: None) is False
    assert guard.evaluate(lambda n: False) is True


def test_short_circuit_skips_atoms() -> None:
    """Operands after a decisive one are not asked; an unknown one does not decide."""
    asked: list[str] = []

    def value_of(values: dict[str, bool | None]) -> Callable[[str], bool | None]:
        def ask(name: str) -> bool | None:
            asked.append(name)
            return values.get(name)
        return ask

    parse_guard("a and b").evaluate(value_of({"a": False}))
    assert asked == ["a"]
    asked.clear()
    parse_guard("(and a b c)").evaluate(value_of({"b": False}))
    assert asked == ["a", "b"]
    asked.clear()
    parse_guard("a or b").evaluate(value_of({"a": True}))
    assert asked == ["a"]
    asked.clear()
    parse_guard("(or a b c)").evaluate(value_of({"a": False, "b": True}))
    assert asked == ["a", "b"]
    asked.clear()
    parse_guard("a and b").evaluate(value_of({}))
    assert asked == ["a", "b"]
    asked.clear()
    TRUE.evaluate(value_of({}))
    assert asked == []


def test_truthy_values_are_coerced() -> None:
    """value_of may answer with any truthy/falsy object (numpy bools, 0/1)."""
    guard = parse_guard("a and not b")
    assert guard.evaluate3(lambda n: {"a": 1, "b": 0}[n]) is True
    assert guard.evaluate3(lambda n: {"a": "yes", "b": []}[n]) is True


def test_compiled_closures_are_cached() -> None:
    """Compiling happens once per guard object: the executor may call compile() every step."""
    guard = parse_guard("(and a (or b c))")
    assert guard.compile() is guard.compile()
    assert guard.compile3() is guard.compile3()
    assert guard.atoms() is guard.atoms()


# --------------------------------------------------------------------------- properties

_NAMES = ["a", "b", "c", "x>3", "X.finished", "a-b"]


def _reserved_free(name: str) -> bool:
    """Whether a generated name is not one of the reserved words."""
    return name.lower() not in RESERVED_WORDS


any_atom_name = st.from_regex(ATOM_PATTERN, fullmatch=True).filter(_reserved_free)


def guards(names: st.SearchStrategy[str], max_leaves: int = 12) -> st.SearchStrategy[Guard]:
    """Random syntax trees over the given atom names (constants now and then)."""
    leaves = st.one_of(
        names.map(Atom),
        names.map(Atom),
        names.map(Atom),
        st.sampled_from([TRUE, FALSE]),
    )

    def extend(children: st.SearchStrategy[Guard]) -> st.SearchStrategy[Guard]:
        return st.one_of(
            children.map(Not),
            st.lists(children, min_size=2, max_size=4).map(lambda xs: And(tuple(xs))),
            st.lists(children, min_size=2, max_size=4).map(lambda xs: Or(tuple(xs))),
        )

    return st.recursive(leaves, extend, max_leaves=max_leaves)


small_guards = guards(st.sampled_from(_NAMES))
values3 = [True, False, None]


def kleene(g: Guard, env: dict[str, bool | None]) -> bool | None:
    """Reference evaluator: every operand evaluated (no short-circuit), Kleene min/max."""
    rank = {False: 0, None: 1, True: 2}
    back = {0: False, 1: None, 2: True}
    if isinstance(g, Const):
        return g.value
    if isinstance(g, Atom):
        return env[g.name]
    if isinstance(g, Not):
        r = kleene(g.operand, env)
        return None if r is None else not r
    results = [rank[kleene(item, env)] for item in g.items]  # type: ignore[attr-defined]
    return back[min(results)] if isinstance(g, And) else back[max(results)]


def assignments(
    names: frozenset[str], domain: list[bool | None]
) -> Iterator[dict[str, bool | None]]:
    """Every assignment of the domain to the names."""
    names_list = sorted(names)
    for combo in itertools.product(domain, repeat=len(names_list)):
        yield dict(zip(names_list, combo))


def random_case(word: str, rnd: random.Random) -> str:
    """The keyword in a random letter case."""
    return rnd.choice([word, word.upper(), word.capitalize()])


def prefix_text(g: Guard, rnd: random.Random) -> str:
    """The guard in upstream prefix form, keywords in random case, operands maybe infix."""
    if isinstance(g, Const):
        return random_case("true" if g.value else "false", rnd)
    if isinstance(g, Atom):
        return g.name
    if rnd.random() < 0.2:
        return "(" + infix_text(g, rnd, "top") + ")"
    if isinstance(g, Not):
        return f"({random_case('not', rnd)} {prefix_text(g.operand, rnd)})"
    op = random_case("and" if isinstance(g, And) else "or", rnd)
    sep = rnd.choice([" ", "  ", "\t", "\n "])
    return f"({op}{sep}" + sep.join(prefix_text(i, rnd) for i in g.items) + ")"  # type: ignore[attr-defined]


def infix_text(g: Guard, rnd: random.Random, ctx: str) -> str:
    """The guard in pnpy's infix extension with random spelling, spacing and brackets."""
    if isinstance(g, (Atom, Const)):
        text = prefix_text(g, rnd)
    elif rnd.random() < 0.15:
        text = prefix_text(g, rnd) if not isinstance(g, Atom) else g.name
    elif isinstance(g, Not):
        sign = rnd.choice(["!", "! ", random_case("not", rnd) + " "])
        text = sign + infix_text(g.operand, rnd, "not")
    else:
        is_and = isinstance(g, And)
        word = "and" if is_and else "or"
        symbol = "&&" if is_and else "||"
        parts = [infix_text(i, rnd, word) for i in g.items]  # type: ignore[attr-defined]
        text = parts[0]
        for part in parts[1:]:
            op = rnd.choice([f" {random_case(word, rnd)} ", f" {symbol} ", symbol])
            text += op + part
        needs = (ctx == "not") or (ctx == "and" and not is_and)
        if needs:
            return "(" + text + ")"
    if rnd.random() < 0.1:
        text = "(" + text + ")"
    return text


@settings(max_examples=300)
@given(guards(any_atom_name))
def test_canonical_form_round_trips(guard: Guard) -> None:
    """Printing canonically then parsing gives back the very same tree."""
    text = str(guard)
    assert parse_guard(text) == guard
    assert parse_guard(f"[{text}]") == guard
    assert str(parse_guard(text)) == text


@settings(max_examples=200)
@given(small_guards, st.randoms(use_true_random=False))
def test_infix_spelling_has_the_same_truth_table(guard: Guard, rnd: random.Random) -> None:
    """Any infix/prefix mix printed for the tree parses to an equivalent formula."""
    text = infix_text(guard, rnd, "top")
    if isinstance(guard, (And, Or)) and rnd.random() < 0.3:
        text = prefix_text(guard, rnd)
        text = text[1:-1]  # upstream's optional outer brackets
    parsed = parse_guard(text)
    assert parsed.atoms() == guard.atoms(), text
    for env in assignments(guard.atoms(), values3):
        assert parsed.evaluate3(env.__getitem__) is kleene(guard, env), (text, env)


@settings(max_examples=200)
@given(small_guards)
def test_short_circuit_equals_full_evaluation(guard: Guard) -> None:
    """For definite values (and unknown ones too), short-circuit agrees with full Kleene."""
    for env in assignments(guard.atoms(), [True, False]):
        asked: list[str] = []

        def value_of(name: str) -> bool | None:
            asked.append(name)  # noqa: B023  (used in this iteration only)
            return env[name]  # noqa: B023

        full = kleene(guard, env)
        assert full is not None
        assert guard.evaluate(value_of) is full
        assert set(asked) <= guard.atoms()
    for env in assignments(guard.atoms(), values3):
        full = kleene(guard, env)
        assert guard.evaluate3(env.__getitem__) is full
        assert guard.evaluate(env.__getitem__) is (full is True)


@pytest.mark.parametrize("value", [True, False, None, 1, 0, "x", ""])
def test_a_compiled_atom_or_constant_holds_exactly_when_its_three_valued_form_is_true(value: object) -> None:
    """`Guard.compile` (the two-valued form the executor calls) agrees with the three-valued one."""
    from pnpy.core.guards import FALSE, TRUE, Atom

    def look(name: str) -> object:
        return value

    atom = Atom("a")
    assert atom.compile()(look) is (atom.evaluate3(look) is True)  # type: ignore[arg-type]
    assert TRUE.compile()(look) is True and FALSE.compile()(look) is False  # type: ignore[arg-type]
