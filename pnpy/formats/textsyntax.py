"""The syntax of PNPgen text plans (`.plan`): a scanner and a recursive-descent parser.

    plan  := seq
    seq   := [stmt] { ";" [stmt] }          -- empty statements are allowed (`a;`)
    stmt  := par { RULE } | RULE | LABEL_x | GOTO_x
    par   := unit { "||" unit }             -- `||` binds tighter than `;`
    unit  := NAME [ "|" SECONDS ] | "{" seq "}" | "<" GUARD "?" seq { ":" GUARD "?" seq } ">"
    RULE  := "!" *if* COND *do* r1; ...; ENDING "!"    -- applies to the previous action

Blanks and newlines separate tokens; `#` starting a token comments out the rest of its line
(so `robot_0#goto` stays a name). Operators are recognised anywhere (upstream looks for them
only in the first characters of what is left). Errors are `PlanError`s at line:column.
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.guards import Guard, GuardSyntaxError, parse_guard
from pnpy.exec_rules.er_format import parse_inline_rule
from pnpy.exec_rules.model import NAME_RE, Rule, RuleSyntaxError

# -- syntax tree ----------------------------------------------------------------------------


@dataclass
class Action:
    """An action, maybe timed (`a|30`)."""

    name: str
    seconds: int | None
    location: Location


@dataclass
class Seq:
    """Statements run one after the other (`a; b`, `{ ... }`)."""

    items: list[Node]
    location: Location


@dataclass
class Par:
    """Branches run in parallel (`{p} || {q}`), joined at the end."""

    branches: list[Node]
    location: Location


@dataclass
class Branch:
    """One `COND ? PLAN` of a conditional."""

    guard: Guard
    body: Seq
    location: Location


@dataclass
class Cond:
    """A conditional `< c1 ? p1 : c2 ? p2 >`: the first branch whose condition holds."""

    branches: list[Branch]
    location: Location


@dataclass
class Label:
    """`LABEL_x`: names the current place, a target for GOTO_x."""

    name: str
    location: Location


@dataclass
class Goto:
    """`GOTO_x`: control goes on at LABEL_x."""

    name: str
    location: Location


@dataclass
class InlineRule:
    """`! *if* c *do* ... !`: a rule on the previous action."""

    rule: Rule
    location: Location


Node = Action | Seq | Par | Cond | Label | Goto | InlineRule

# -- scanner --------------------------------------------------------------------------------

_NAME = re.compile(NAME_RE.pattern)
_PUNCT = ("||", "|", ";", "{", "}", "<", ">", "?", ":", "!")


@dataclass(frozen=True)
class Token:
    """A token and where it starts (offset into the text)."""

    kind: str
    """`name`, one of the punctuation strings, `rule` (text: what is between the `!`s;
    offset: the first `!`) or `eof`."""
    text: str
    offset: int


class Scanner:
    """Tokens of a text plan on demand, with offsets that map back to line:column."""

    def __init__(self, text: str, source: str) -> None:
        self.text = text
        self.source = source
        self.pos = 0
        self._line_starts = [0] + [m.end() for m in re.finditer(r"\n", text)]
        self._peeked: Token | None = None

    def location(self, offset: int) -> Location:
        """The line:column of a text offset."""
        line = bisect.bisect_right(self._line_starts, offset)
        return Location(self.source, line, offset - self._line_starts[line - 1] + 1)

    def error(self, message: str, offset: int) -> PlanError:
        """A PlanError located at a text offset."""
        return PlanError(message, self.location(offset))

    def _skip_blanks(self) -> None:
        """Skip blanks and `#` comments (a `#` that starts a token)."""
        text = self.text
        while self.pos < len(text):
            ch = text[self.pos]
            if ch.isspace():
                self.pos += 1
            elif ch == "#":
                end = text.find("\n", self.pos)
                self.pos = len(text) if end < 0 else end
            else:
                return

    def peek(self) -> Token:
        """The next token, not consumed."""
        if self._peeked is None:
            self._peeked = self._scan()
        return self._peeked

    def next(self) -> Token:
        """The next token, consumed."""
        tok = self.peek()
        self._peeked = None
        return tok

    def _scan(self) -> Token:
        """Read one token at the current position."""
        self._skip_blanks()
        start = self.pos
        text = self.text
        if start >= len(text):
            return Token("eof", "", start)
        m = _NAME.match(text, start)
        if m:
            self.pos = m.end()
            return Token("name", m.group(0), start)
        for punct in _PUNCT:
            if text.startswith(punct, start):
                self.pos = start + len(punct)
                if punct == "!":
                    return self._rule(start)
                return Token(punct, punct, start)
        raise self.error(f"unexpected character {text[start]!r}", start)

    def _rule(self, start: int) -> Token:
        """An inline rule: everything up to the closing `!`."""
        end = self.text.find("!", start + 1)
        if end < 0:
            raise self.error("inline rule '!' is not closed by a second '!'", start)
        self.pos = end + 1
        return Token("rule", self.text[start + 1 : end], start)

    def raw_until_question(self) -> tuple[str, int]:
        """The raw text of a condition up to its `?` (consumed), and its offset."""
        assert self._peeked is None
        self._skip_blanks()
        start = self.pos
        text = self.text
        i = start
        while i < len(text) and text[i] not in "?;{}:":
            i += 1
        if i >= len(text) or text[i] != "?":
            raise self.error("expected '?' after the condition of a branch (< COND ? PLAN : ... >)", i)
        self.pos = i + 1
        return text[start:i].rstrip(), start


# -- parser ---------------------------------------------------------------------------------

_ENDS = ("}", ":", ">", "eof")


class Parser:
    """Recursive descent over a Scanner (see the grammar in the module docstring)."""

    def __init__(self, text: str, source: str) -> None:
        self.scan = Scanner(text, source)

    def loc(self, tok: Token) -> Location:
        """Where a token starts."""
        return self.scan.location(tok.offset)

    def parse(self) -> Seq:
        """The whole plan; anything left over is an error."""
        seq = self.seq()
        tok = self.scan.peek()
        if tok.kind != "eof":
            raise self.scan.error(f"unexpected {tok.text!r}", tok.offset)
        return seq

    def seq(self) -> Seq:
        """Statements separated by ';' up to a closing '}', ':', '>' or the end."""
        start = self.scan.peek()
        items: list[Node] = []
        while True:
            tok = self.scan.peek()
            if tok.kind in _ENDS:
                break
            if tok.kind == ";":
                self.scan.next()
                continue
            if tok.kind == "rule":
                items.append(self.inline_rule())
                continue
            items.append(self.stmt())
            tok = self.scan.peek()
            if tok.kind not in (";", "rule", *_ENDS):
                raise self.scan.error(f"expected ';' before {tok.text!r}", tok.offset)
        return Seq(items, self.loc(start))

    def stmt(self) -> Node:
        """A label, a goto, or a parallel group (one unit when no `||`)."""
        tok = self.scan.peek()
        if tok.kind == "name" and tok.text.startswith("LABEL_"):
            self.scan.next()
            return Label(self._label_name(tok, "LABEL_"), self.loc(tok))
        if tok.kind == "name" and tok.text.startswith("GOTO_"):
            self.scan.next()
            return Goto(self._label_name(tok, "GOTO_"), self.loc(tok))
        return self.par()

    def _label_name(self, tok: Token, prefix: str) -> str:
        name = tok.text[len(prefix) :]
        if not name:
            raise self.scan.error(f"{prefix} needs a label name", tok.offset)
        return name

    def par(self) -> Node:
        """Units joined by '||'."""
        first = self.scan.peek()
        branches = [self.unit()]
        while self.scan.peek().kind == "||":
            self.scan.next()
            branches.append(self.unit())
        return branches[0] if len(branches) == 1 else Par(branches, self.loc(first))

    def unit(self) -> Node:
        """An action, a `{ }` group or a conditional."""
        tok = self.scan.next()
        if tok.kind == "name":
            if tok.text.startswith(("LABEL_", "GOTO_")):
                raise self.scan.error(f"{tok.text} cannot be a branch of '||'", tok.offset)
            return self.action(tok)
        if tok.kind == "{":
            body = self.seq()
            close = self.scan.next()
            if close.kind != "}":
                raise self.scan.error(f"expected '}}' to close the '{{' at {self.loc(tok)}", close.offset)
            if not body.items:
                raise self.scan.error("empty '{ }'", tok.offset)
            return body
        if tok.kind == "<":
            return self.conditional(tok)
        what = "the end of the plan" if tok.kind == "eof" else repr(tok.text)
        raise self.scan.error(f"expected an action, '{{' or '<', found {what}", tok.offset)

    def action(self, tok: Token) -> Action:
        """An action name, maybe followed by `|SECONDS`."""
        seconds = None
        if self.scan.peek().kind == "|":
            self.scan.next()
            num = self.scan.next()
            if num.kind != "name" or not num.text.isdigit() or int(num.text) <= 0:
                raise self.scan.error("expected a positive number of seconds after '|'", num.offset)
            seconds = int(num.text)
        return Action(tok.text, seconds, self.loc(tok))

    def conditional(self, open_tok: Token) -> Cond:
        """The branches of `< c ? p : ... >` (the `<` already read)."""
        branches: list[Branch] = []
        while True:
            text, offset = self.scan.raw_until_question()
            if not text:
                raise self.scan.error("empty condition before '?'", offset)
            try:
                guard = parse_guard(text)
            except GuardSyntaxError as exc:
                raise self.scan.error(f"condition does not parse: {exc.message}", offset + exc.column - 1) from None
            body = self.seq()
            branches.append(Branch(guard, body, self.scan.location(offset)))
            tok = self.scan.next()
            if tok.kind == ">":
                return Cond(branches, self.loc(open_tok))
            if tok.kind != ":":
                raise self.scan.error(f"expected ':' or '>' to go on with the '<' at {self.loc(open_tok)}", tok.offset)

    def inline_rule(self) -> InlineRule:
        """An inline rule token parsed as a rule; errors point into the plan."""
        tok = self.scan.next()
        body, at = tok.text, tok.offset + 1
        lead = len(body) - len(body.lstrip())
        try:
            rule = parse_inline_rule(body, self.scan.location(at + lead))
        except RuleSyntaxError as exc:
            raise self.scan.error(exc.message, at + exc.column - 1) from None
        return InlineRule(rule, self.loc(tok))


def parse_text_plan(text: str, source: str) -> Seq:
    """The syntax tree of a text plan."""
    return Parser(text, source).parse()
