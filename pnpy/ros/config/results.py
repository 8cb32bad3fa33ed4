"""What an action's result or a service's response says: fluents set from tests on its fields
(``result:``), and the boolean field that tells whether a service call succeeded
(``success:``). `check_test` also checks topic conditions' tests."""

from __future__ import annotations

from pnpy.core.diagnostics import Location
from pnpy.core.located_yaml import Node
from pnpy.ros.config.values import ATOM
from pnpy.ros.expr import ExprError, FieldTest, parse_test
from pnpy.ros.interfaces import InterfaceError, fields_of, resolve_field
from pnpy.runtime.actions.bindings import BindingError


def result_tests(n: Node, result_cls: type, label: str) -> list[tuple[str, FieldTest]]:
    if not n.is_mapping:
        raise BindingError("result: must map fluent names to tests on the result (field OP value)", n.loc)
    out: list[tuple[str, FieldTest]] = []
    for fluent, tnode in n.value.items():
        if not ATOM.match(fluent):
            raise BindingError(f"{fluent!r} is not a guard atom name", tnode.key_loc or tnode.loc)
        out.append((fluent, field_test(tnode, result_cls, label)))
    return out


def field_test(tnode: Node, msg_cls: type, label: str) -> FieldTest:
    if not isinstance(tnode.value, str):
        raise BindingError(f'expected a test such as "field < 0.2", got {tnode.value!r}', tnode.loc)
    try:
        test = parse_test(tnode.value)
    except ExprError as exc:
        raise BindingError(str(exc), tnode.loc) from None
    check_test(test, msg_cls, label, tnode.loc)
    return test


def check_test(test: FieldTest, msg_cls: type, label: str, loc: Location) -> None:
    """The test's field exists in ``msg_cls`` and its literal can be compared with it."""
    try:
        info = resolve_field(msg_cls, test.path, label)
    except InterfaceError as exc:
        raise BindingError(str(exc), loc) from None
    if test.op is None:
        if not info.is_bool:
            raise BindingError(
                f"{label} field {test.path_text} is a {info.ros_type}, not a boolean: compare it (field < value)", loc
            )
        return
    lit = test.literal
    ok = (
        (isinstance(lit, bool) and info.is_bool)
        or (isinstance(lit, (int, float)) and not isinstance(lit, bool) and info.is_number)
        or (isinstance(lit, str) and info.is_text)
    )
    if not ok:
        raise BindingError(
            f"{label} field {test.path_text} is a {info.ros_type}: it cannot be compared with {lit!r}", loc
        )


def success_field(n: Node | None, kind: str, parts: dict[str, type], type_name: str) -> tuple[str | int, ...] | None:
    if kind != "srv":
        if n is not None:
            raise BindingError("success: is for service bindings only", n.key_loc or n.loc)
        return None
    response = parts["response"]
    if n is None:
        return ("success",) if fields_of(response).get("success") == "boolean" else None
    if n.value is None:
        return None
    if not isinstance(n.value, str):
        raise BindingError("success: names a boolean field of the response (or null)", n.loc)
    path = tuple(n.value.split("."))
    try:
        info = resolve_field(response, path, f"{type_name} response")
    except InterfaceError as exc:
        raise BindingError(str(exc), n.loc) from None
    if not info.is_bool:
        raise BindingError(f"success: {n.value} is a {info.ros_type}, not a boolean", n.loc)
    return path
