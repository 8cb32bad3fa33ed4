"""Guards: the conditions written in brackets on PNP transitions (``[not obstacle]``).

This module parses a guard's text into an immutable syntax tree, prints it back in the
canonical upstream prefix form, and evaluates it against the current fluent values.

The language (see ``docs/guards.md`` for the full reference):

* upstream PNP prefix formulas: ``ATOM``, ``(and c c ...)``, ``(or c c ...)``, ``(not c)``,
  keywords in any letter case, the outermost brackets optional (``and a b``, ``not a``);
* pnpy's extension: ``!a``, ``a && b``, ``a || b`` and the infix words ``a and b``,
  ``a or b``, ``not a``, with brackets for grouping; precedence ``not`` > ``and`` > ``or``;
* the literals ``true`` and ``false`` (a pnpy extension: reserved words, like the keywords);
* the empty guard (empty text, or ``[]``) is always true.

Evaluation is Kleene three-valued: a fluent may be unknown (``None``), and a guard whose
value is unknown does not hold, so a transition fires only on a definitely true guard.
Evaluation short-circuits and runs through closures compiled once per guard and cached.

No ``eval``/``exec`` is used anywhere: the parser is a small hand-written recursive descent.
"""

from __future__ import annotations

import functools
import re
import string
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, ClassVar, NoReturn

__all__ = [
    "ATOM_PATTERN",
    "And",
    "Atom",
    "Const",
    "Eval",
    "Eval3",
    "FALSE",
    "Guard",
    "GuardSyntaxError",
    "INTERNAL_SUFFIXES",
    "MAX_DEPTH",
    "Not",
    "Or",
    "RESERVED_WORDS",
    "TRUE",
    "ValueOf",
    "all_of",
    "any_of",
    "internal_condition",
    "is_atom",
    "parse_guard",
]

#: What a guard asks the world: the value of one atom; ``None`` means unknown.
ValueOf = Callable[[str], bool | None]
#: A compiled guard giving the three-valued result (``True``, ``False`` or ``None``).
Eval3 = Callable[[ValueOf], bool | None]
#: A compiled guard saying whether it holds (definitely true).
Eval = Callable[[ValueOf], bool]

#: The atom alphabet: upstream's, plus ``_`` (upstream's own plans use ``timed_out``, ``X_true``).
ATOM_PATTERN = r'[A-Za-z][-@A-Za-z0-9._#{,}<>"+^/_]*'
_ATOM_RE = re.compile(ATOM_PATTERN)
#: Atoms of PNML input: upstream accepts any name without blanks or guard operators.
PNML_ATOM_PATTERN = r"[^ \t\r\n\f\v()!&|\[\]]+"
_PNML_ATOM_RE = re.compile(PNML_ATOM_PATTERN)
_ATOM_START = frozenset(string.ascii_letters)
_ATOM_CHARS = frozenset(string.ascii_letters + string.digits + '-@._#{,}<>"+^/_')
_BLANKS = " \t\r\n\f\v"

#: Words that can never be atoms, in any letter case (compared lower-cased).
RESERVED_WORDS = frozenset({"and", "or", "not", "true", "false"})

#: Suffixes that make ``X.suffix`` an internal condition of executable ``X``.
INTERNAL_SUFFIXES = frozenset({"finished", "failed", "running"})

#: Nesting limit (brackets plus negations) of a parsed guard: keeps recursion bounded.
MAX_DEPTH = 100


class GuardSyntaxError(ValueError):
    """A guard's text does not parse; says where (1-based column) and why."""

    def __init__(self, message: str, column: int, text: str) -> None:
        """Keep the parts apart so a loader can add the file and line around them."""
        super().__init__(message, column, text)
        self.message: str = message
        self.column: int = column
        self.text: str = text

    def __str__(self) -> str:
        """``col N: message``, the form the executor embeds in its load-time errors."""
        return f"col {self.column}: {self.message}"

    def pointer(self) -> str:
        """The guard text with a caret under the offending column, for humans."""
        line = self.text.replace("\t", " ").replace("\n", " ").replace("\r", " ")
        return f"{line}\n{' ' * (self.column - 1)}^"


# --------------------------------------------------------------------------- syntax tree


class Guard:
    """Base of the immutable guard syntax tree; offers printing and (compiled) evaluation."""

    __slots__ = ()

    def atoms(self) -> frozenset[str]:
        """Names of all atoms in the guard (what it may ask ``value_of`` about)."""
        cached = self.__dict__.get("_atoms")
        if cached is None:
            cached = frozenset(self._collect_atoms())
            object.__setattr__(self, "_atoms", cached)
        return cached

    def _collect_atoms(self) -> Iterable[str]:
        """Atom names below this node (with repeats); overridden by the node kinds."""
        raise NotImplementedError

    def compile3(self) -> Eval3:
        """The guard as nested closures giving True/False/None; built once, then cached."""
        fn = self.__dict__.get("_fn3")
        if fn is None:
            fn = self._build3()
            object.__setattr__(self, "_fn3", fn)
        return fn

    def compile(self) -> Eval:
        """The guard as a closure saying whether it holds (unknown counts as not); cached."""
        fn = self.__dict__.get("_fn")
        if fn is None:
            fn3 = self.compile3()

            def holds(value_of: ValueOf) -> bool:
                return fn3(value_of) is True

            fn = holds
            object.__setattr__(self, "_fn", fn)
        return fn

    def _build3(self) -> Eval3:
        """Build this node's three-valued closure; overridden by the node kinds."""
        raise NotImplementedError

    def evaluate3(self, value_of: ValueOf) -> bool | None:
        """Kleene value of the guard: True, False, or None when it cannot be decided."""
        return self.compile3()(value_of)

    def evaluate(self, value_of: ValueOf) -> bool:
        """Whether the guard holds, i.e. is definitely true; unknown means it does not."""
        return self.compile3()(value_of) is True

    def _fmt(self) -> str:
        """Canonical prefix text of this node inside a larger guard."""
        raise NotImplementedError

    def __str__(self) -> str:
        """Canonical upstream prefix form, e.g. ``(and a (not b))``; always-true is ``""``."""
        return self._fmt()

    def __getstate__(self) -> dict[str, Any]:
        """Pickle the fields only, never the cached closures."""
        return {k: v for k, v in self.__dict__.items() if not k.startswith("_")}


@dataclass(frozen=True)
class Const(Guard):
    """A constant guard: ``TRUE`` (the empty guard, ``[]``, ``true``) or ``FALSE``."""

    value: bool

    def __post_init__(self) -> None:
        """Only real booleans, so that ``Const(1)`` cannot sneak in."""
        if not isinstance(self.value, bool):
            raise TypeError(f"Const needs a bool, got {self.value!r}")

    def _collect_atoms(self) -> Iterable[str]:
        return ()

    def _build3(self) -> Eval3:
        value = self.value

        def const(value_of: ValueOf) -> bool | None:
            return value

        return const

    def _fmt(self) -> str:
        return "true" if self.value else "false"

    def __str__(self) -> str:
        """The always-true guard prints as the empty guard; false as ``false``."""
        return "" if self.value else "false"


TRUE = Const(True)
FALSE = Const(False)


@dataclass(frozen=True)
class Atom(Guard):
    """A condition asked of the world by name (``obstacle``, ``X.finished``)."""

    name: str

    def __post_init__(self) -> None:
        """Reject names the parser could never read back, so ``str`` always re-parses (PNML's
        wider names need ``parse_guard(text, any_names=True)``)."""
        if not _is_any_atom(self.name):
            raise ValueError(f"not a valid guard atom: {self.name!r}")

    def _collect_atoms(self) -> Iterable[str]:
        return (self.name,)

    def _build3(self) -> Eval3:
        name = self.name

        def atom(value_of: ValueOf) -> bool | None:
            v = value_of(name)
            if v is None:
                return None
            return True if v else False

        return atom

    def _fmt(self) -> str:
        return self.name


@dataclass(frozen=True)
class Not(Guard):
    """Negation; unknown stays unknown."""

    operand: Guard

    def __post_init__(self) -> None:
        """Only guards as operand."""
        if not isinstance(self.operand, Guard):
            raise TypeError(f"Not needs a Guard, got {self.operand!r}")

    def _collect_atoms(self) -> Iterable[str]:
        return self.operand._collect_atoms()

    def _build3(self) -> Eval3:
        inner = self.operand.compile3()

        def neg(value_of: ValueOf) -> bool | None:
            r = inner(value_of)
            return None if r is None else not r

        return neg

    def _fmt(self) -> str:
        return f"(not {self.operand._fmt()})"


def _check_items(kind: str, items: Any) -> tuple[Guard, ...]:
    """Operands of and/or as a tuple of at least two guards (what the prefix form needs)."""
    operands: tuple[Any, ...] = tuple(items)
    if len(operands) < 2:
        raise ValueError(f"{kind} needs at least two operands, got {len(operands)}")
    for item in operands:
        if not isinstance(item, Guard):
            raise TypeError(f"{kind} operands must be Guards, got {item!r}")
    return operands


@dataclass(frozen=True)
class _Junction(Guard):
    """And / Or: two or more operands, decided as soon as one operand has the `decisive`
    value (False for And, True for Or); unknown operands never stop evaluation early."""

    items: tuple[Guard, ...]
    decisive: ClassVar[bool]
    keyword: ClassVar[str]

    def __post_init__(self) -> None:
        """Store the operands as a tuple (lists are accepted) and check there are >= 2."""
        object.__setattr__(self, "items", _check_items(type(self).__name__, self.items))

    def _collect_atoms(self) -> Iterable[str]:
        return [n for item in self.items for n in item._collect_atoms()]

    def _build3(self) -> Eval3:
        fns = tuple(item.compile3() for item in self.items)
        decisive, other = self.decisive, not self.decisive
        if len(fns) == 2:
            f, g = fns

            def junction2(value_of: ValueOf) -> bool | None:
                r = f(value_of)
                if r is decisive:
                    return decisive
                s = g(value_of)
                if s is decisive:
                    return decisive
                return None if (r is None or s is None) else other

            return junction2

        def junction_n(value_of: ValueOf) -> bool | None:
            unknown = False
            for fn in fns:
                r = fn(value_of)
                if r is decisive:
                    return decisive
                if r is None:
                    unknown = True
            return None if unknown else other

        return junction_n

    def _fmt(self) -> str:
        return f"({self.keyword} " + " ".join(item._fmt() for item in self.items) + ")"


@dataclass(frozen=True)
class And(_Junction):
    """Conjunction of two or more guards; false as soon as one operand is false."""

    decisive: ClassVar[bool] = False
    keyword: ClassVar[str] = "and"


@dataclass(frozen=True)
class Or(_Junction):
    """Disjunction of two or more guards; true as soon as one operand is true."""

    decisive: ClassVar[bool] = True
    keyword: ClassVar[str] = "or"


def all_of(guards: Iterable[Guard]) -> Guard:
    """Conjunction of any number of guards: TRUE operands dropped, none gives TRUE, one itself."""
    items = tuple(g for g in guards if g != TRUE)
    if not items:
        return TRUE
    return items[0] if len(items) == 1 else And(items)


def any_of(guards: Iterable[Guard]) -> Guard:
    """Disjunction of any number of guards: FALSE operands dropped, none gives FALSE, one itself."""
    items = tuple(g for g in guards if g != FALSE)
    if not items:
        return FALSE
    return items[0] if len(items) == 1 else Or(items)


def is_atom(name: object) -> bool:
    """Whether ``name`` can be a guard atom: the atom alphabet, and not a reserved word."""
    return (
        isinstance(name, str)
        and _ATOM_RE.fullmatch(name) is not None
        and name.lower() not in RESERVED_WORDS
    )


def _is_any_atom(name: object) -> bool:
    """Whether ``name`` is an atom of PNML input (see PNML_ATOM_PATTERN), not a reserved word."""
    return isinstance(name, str) and _PNML_ATOM_RE.fullmatch(name) is not None and name.lower() not in RESERVED_WORDS


def internal_condition(atom: str) -> tuple[str, str] | None:
    """``'X.finished'`` -> ``('X', 'finished')``: an atom about executable X's own state.

    Internal means exactly one dot, a non-empty executable name before it, and a suffix among
    ``finished``, ``failed`` (upstream) and ``running`` (pnpy). Anything else is external: None.
    """
    if atom.count(".") != 1:
        return None
    executable, _, suffix = atom.partition(".")
    if not executable or suffix not in INTERNAL_SUFFIXES:
        return None
    return executable, suffix


# --------------------------------------------------------------------------- tokens

_LP, _RP, _NOT, _AND, _OR, _CONST, _ATOM, _EOF = "(", ")", "not", "and", "or", "const", "atom", "eof"
_KEYWORDS = {"and": _AND, "or": _OR, "not": _NOT, "true": _CONST, "false": _CONST}
_OPERAND_START = frozenset({_LP, _NOT, _CONST, _ATOM})


@dataclass(frozen=True, slots=True)
class _Tok:
    """One token: its kind, its text as written, and its 1-based column in the whole text."""

    kind: str
    text: str
    col: int


def _describe(tok: _Tok) -> str:
    """How an error message names a token."""
    if tok.kind == _EOF:
        return "the end of the guard"
    if tok.kind == _ATOM:
        return f"atom {tok.text!r}"
    return repr(tok.text)


_TOKEN_RE = re.compile(r"([ \t\r\n\f\v]+)|([()])|(&&|\|\|)|(!)|(" + ATOM_PATTERN + ")")
_PNML_TOKEN_RE = re.compile(r"([ \t\r\n\f\v]+)|([()])|(&&|\|\|)|(!)|(" + PNML_ATOM_PATTERN + ")")


def _tokenize(text: str, start: int, end: int, any_names: bool = False) -> list[_Tok]:
    """Split ``text[start:end]`` into tokens; columns count from the start of ``text``.

    One regular-expression match per token, so long guards cost linear time. With
    ``any_names`` (PNML input), an atom is any run of characters that are not blanks or
    guard operators, as upstream reads them (PNPgen names timed actions `5`: `[5.finished]`).
    """
    toks: list[_Tok] = []
    match = (_PNML_TOKEN_RE if any_names else _TOKEN_RE).match
    i = start
    while i < end:
        m = match(text, i, end)
        if m is None:
            _bad_character(text, i, end)
        group = m.lastindex
        word = m.group()
        if group == 2:
            toks.append(_Tok(word, word, i + 1))
        elif group == 3:
            toks.append(_Tok(_AND if word == "&&" else _OR, word, i + 1))
        elif group == 4:
            toks.append(_Tok(_NOT, word, i + 1))
        elif group == 5:
            toks.append(_Tok(_KEYWORDS.get(word.lower(), _ATOM), word, i + 1))
        i = m.end()
    toks.append(_Tok(_EOF, "", end + 1))
    return toks


def _bad_character(text: str, i: int, end: int) -> NoReturn:
    """Raise the error for a character no token can start with."""
    c, col = text[i], i + 1
    if c == "&" or c == "|":
        raise GuardSyntaxError(f"single {c!r} is not an operator; write {c + c!r}", col, text)
    if c in _ATOM_CHARS:
        raise GuardSyntaxError(f"an atom must start with a letter, not {c!r}", col, text)
    if c == "[" or c == "]":
        raise GuardSyntaxError(f"{c!r} cannot appear inside a guard; group with '(' and ')'", col, text)
    raise GuardSyntaxError(f"character {c!r} is not allowed in a guard", col, text)


# --------------------------------------------------------------------------- parser


class _Parser:
    """Recursive descent over the tokens of one guard.

    group   := prefix | infix                      (inside brackets, or the whole guard)
    prefix  := ('and' | 'or') unary unary+         (word keywords only)
    infix   := conj (('or' | '||') conj)*
    conj    := unary (('and' | '&&') unary)*
    unary   := ('not' | '!') unary | primary
    primary := ATOM | 'true' | 'false' | '(' group ')'
    """

    def __init__(self, text: str, toks: list[_Tok]) -> None:
        """Start at the first token."""
        self.text = text
        self.toks = toks
        self.i = 0
        self.depth = 0

    def peek(self) -> _Tok:
        """The current token (EOF at the end, never past it)."""
        return self.toks[self.i]

    def advance(self) -> _Tok:
        """Consume and return the current token."""
        tok = self.toks[self.i]
        if tok.kind != _EOF:
            self.i += 1
        return tok

    def fail(self, message: str, col: int) -> NoReturn:
        """Raise the syntax error for this guard."""
        raise GuardSyntaxError(message, col, self.text)

    def enter(self, tok: _Tok) -> None:
        """One nesting level deeper (a bracket or a negation), bounded by MAX_DEPTH."""
        self.depth += 1
        if self.depth > MAX_DEPTH:
            self.fail(f"guard nested more than {MAX_DEPTH} levels deep", tok.col)

    def parse(self) -> Guard:
        """The whole guard: empty text is TRUE; otherwise one group and the end."""
        if self.peek().kind == _EOF:
            return TRUE
        guard = self.group(None)
        tok = self.peek()
        if tok.kind == _RP:
            self.fail("')' has no matching '('", tok.col)
        if tok.kind != _EOF:  # pragma: no cover - group() reports every other leftover
            self.fail(f"unexpected {_describe(tok)}", tok.col)
        return guard

    def group(self, opener: _Tok | None) -> Guard:
        """The contents of a bracket pair (``opener``) or of the whole guard (None)."""
        first = self.peek()
        if first.kind in (_AND, _OR) and first.text.isalpha():
            return self.prefix()
        start = self.i
        guard = self.infix()
        tok = self.peek()
        if tok.kind in _OPERAND_START:
            if isinstance(guard, Atom) and self.i == start + 1:
                hint = "" if opener else f", or 'and'/'or' is missing after {first.text!r}"
                self.fail(
                    f"unknown operator {first.text!r}: expected 'and', 'or' or 'not'{hint}",
                    first.col,
                )
            if isinstance(guard, Not) and first.kind == _NOT:
                self.fail(f"{first.text!r} takes exactly one operand; found {_describe(tok)}", tok.col)
            closer = "')'" if opener else "the end of the guard"
            self.fail(
                f"expected 'and', 'or' or {closer}, found {_describe(tok)}", tok.col
            )
        return guard

    def prefix(self) -> Guard:
        """Upstream's ``(and c c ...)`` / ``(or c c ...)``, brackets already consumed."""
        op = self.advance()
        items: list[Guard] = []
        while self.peek().kind in _OPERAND_START:
            items.append(self.unary())
        tok = self.peek()
        if tok.kind in (_AND, _OR):
            if tok.text.isalpha():
                message = (
                    f"{tok.text!r} among the operands of ({op.text} ...): a nested form needs "
                    f"its own brackets, e.g. ({op.text} a ({tok.text} b c))"
                )
            else:
                message = f"infix {tok.text!r} cannot be mixed into a prefix ({op.text} ...) form"
            self.fail(message, tok.col)
        if len(items) < 2:
            self.fail(
                f"({op.text} ...) needs at least two operands, found {len(items)}", op.col
            )
        return (And if op.kind == _AND else Or)(tuple(items))

    def infix(self) -> Guard:
        """A disjunction of conjunctions; a chain ``a or b or c`` is one n-ary Or."""
        items = [self.conj()]
        while self.peek().kind == _OR:
            self.advance()
            items.append(self.conj())
        return items[0] if len(items) == 1 else Or(tuple(items))

    def conj(self) -> Guard:
        """A conjunction of unaries; a chain ``a and b and c`` is one n-ary And."""
        items = [self.unary()]
        while self.peek().kind == _AND:
            self.advance()
            items.append(self.unary())
        return items[0] if len(items) == 1 else And(tuple(items))

    def unary(self) -> Guard:
        """``not x`` / ``!x`` (any number of them), or a primary."""
        tok = self.peek()
        if tok.kind == _NOT:
            self.advance()
            self.enter(tok)
            operand = self.unary()
            self.depth -= 1
            return Not(operand)
        return self.primary()

    def primary(self) -> Guard:
        """An atom, a literal, or a bracketed group."""
        tok = self.peek()
        if tok.kind == _ATOM:
            self.advance()
            return Atom(tok.text)
        if tok.kind == _CONST:
            self.advance()
            return TRUE if tok.text.lower() == "true" else FALSE
        if tok.kind == _LP:
            self.advance()
            self.enter(tok)
            if self.peek().kind == _RP:
                self.fail("empty brackets '()': expected a condition inside", tok.col)
            if self.peek().kind == _EOF:
                self.fail("'(' is never closed", tok.col)
            guard = self.group(tok)
            close = self.peek()
            if close.kind == _EOF:
                self.fail("'(' is never closed", tok.col)
            self.advance()  # group() leaves only ')' or the end here
            self.depth -= 1
            return guard
        self.missing_operand(tok)

    def missing_operand(self, tok: _Tok) -> NoReturn:
        """Report that an operand was expected where ``tok`` is."""
        prev = self.toks[self.i - 1] if self.i > 0 else None
        if tok.kind == _EOF:
            assert prev is not None  # empty text never gets here
            self.fail(f"missing operand after {prev.text!r}", prev.col)
        if tok.kind == _RP and prev is None:
            self.fail("')' has no matching '('", tok.col)
        if prev is None or prev.kind == _LP:
            self.fail(f"{tok.text!r} needs an operand on its left", tok.col)
        self.fail(
            f"missing operand between {prev.text!r} and {tok.text!r}", tok.col
        )


def parse_guard(text: str, any_names: bool = False) -> Guard:
    """Parse a guard's text (with or without its ``[...]``) into a Guard; empty is TRUE.

    ``any_names``: PNML's atoms (any name without blanks or operators, see `_tokenize`).
    Raises GuardSyntaxError with the 1-based column, in ``text``, where the problem is.
    Guards are immutable, so a text parsed before (an aliased guard) is not parsed again.
    """
    if not isinstance(text, str):
        raise TypeError(f"a guard is text, got {type(text).__name__}")
    return _parse_cached(text, any_names)


@functools.lru_cache(maxsize=4096)
def _parse_cached(text: str, any_names: bool) -> Guard:
    start, end = 0, len(text)
    while start < end and text[start] in _BLANKS:
        start += 1
    while end > start and text[end - 1] in _BLANKS:
        end -= 1
    if start < end and text[start] == "[":
        if text[end - 1] != "]" or end - start < 2:
            raise GuardSyntaxError("'[' is never closed", start + 1, text)
        start, end = start + 1, end - 1
    return _Parser(text, _tokenize(text, start, end, any_names)).parse()
