"""A tiny XML tree with line and column numbers, read with expat.

The standard ElementTree forgets where elements were; plan errors must name the line, so
PNML is read into these nodes instead. Document type declarations with entities are refused
(no entity expansion attacks, no external fetches).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from xml.parsers import expat


@dataclass
class Node:
    tag: str
    attrs: dict[str, str]
    line: int
    column: int
    children: list[Node] = field(default_factory=list)
    text: str = ""

    def find(self, path: str) -> Node | None:
        """First descendant along a `a/b/c` path of child tags."""
        node: Node | None = self
        for part in path.split("/"):
            if node is None:
                return None
            node = next((c for c in node.children if c.tag == part), None)
        return node

    def findall(self, tag: str) -> list[Node]:
        return [c for c in self.children if c.tag == tag]

    def findtext(self, path: str) -> str | None:
        node = self.find(path)
        return None if node is None else node.text


class XmlError(ValueError):
    """Malformed XML; `line` and `column` are 1-based."""

    def __init__(self, message: str, line: int | None, column: int | None) -> None:
        super().__init__(message)
        self.message = message
        self.line = line
        self.column = column


def parse_xml(data: bytes) -> Node:
    """Parse bytes into a Node tree; raises XmlError with the position of the problem."""
    parser = expat.ParserCreate()
    stack: list[Node] = []
    root: list[Node] = []

    def start(tag: str, attrs: dict[str, str]) -> None:
        node = Node(_local(tag), dict(attrs), parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)
        if stack:
            stack[-1].children.append(node)
        else:
            root.append(node)
        stack.append(node)

    def end(tag: str) -> None:
        node = stack.pop()
        node.text = node.text.strip()

    def chars(data: str) -> None:
        if stack:
            stack[-1].text += data

    def entity(*_args: object) -> None:
        raise XmlError("entity declarations are not allowed", parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = chars
    parser.EntityDeclHandler = entity
    parser.buffer_text = True
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise XmlError(f"malformed XML: {expat.ErrorString(exc.code)}", exc.lineno, exc.offset + 1) from None
    if not root:
        raise XmlError("no XML element found", 1, 1)
    return root[0]


def _local(tag: str) -> str:
    """Drop a namespace prefix (`pnml:place` or `{uri}place`)."""
    return tag.rsplit("}", 1)[-1].rsplit(":", 1)[-1]
