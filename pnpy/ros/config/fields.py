"""The fields of a goal, request or message: literals, ``$param`` and ``$param.column``
references to a parameter's table row, ``${...}`` text templates, and the parameters they
declare; each resolved against the interface type when the file is read."""

from __future__ import annotations

import re
from typing import Any

from pnpy.core.diagnostics import Location
from pnpy.core.located_yaml import Node
from pnpy.ros.config.model import TEMPLATE_REF, FieldValue
from pnpy.ros.config.values import PARAM_NAME
from pnpy.ros.interfaces import FieldInfo, InterfaceError, convert, resolve_field
from pnpy.runtime.actions.bindings import BindingError, no_unknown
from pnpy.runtime.actions.params import REQUIRED

_REF = re.compile(r"^\$([A-Za-z_][A-Za-z0-9_]*)(?:\.([A-Za-z_][A-Za-z0-9_]*))?$")
_TYPE_WORDS = {"int": int, "float": float, "str": str, "bool": bool, "any": Any}


def tables_of(n: Node | None) -> dict[str, tuple[dict[str, dict[str, Any]], Node]]:
    out: dict[str, tuple[dict[str, dict[str, Any]], Node]] = {}
    if n is None or n.value is None:
        return out
    if not n.is_mapping:
        raise BindingError("tables: must map parameter names to tables (row -> column -> value)", n.loc)
    for pname, tnode in n.value.items():
        if not PARAM_NAME.match(pname):
            raise BindingError(f"table name {pname!r} must be a parameter name", tnode.key_loc or tnode.loc)
        if not tnode.is_mapping or not tnode.value:
            raise BindingError(f"table {pname!r} must map row names to columns ({{A: {{x: 1.0}}}})", tnode.loc)
        rows: dict[str, dict[str, Any]] = {}
        for row, rnode in tnode.value.items():
            if not rnode.is_mapping:
                raise BindingError(f"row {row!r} of table {pname!r} must map column names to values", rnode.loc)
            rows[row] = {c: v.plain() for c, v in rnode.value.items()}
        out[pname] = (rows, tnode)
    return out


def field_values(
    msg_cls: type,
    label: str,
    path: str,
    vnode: Node,
    tables: dict[str, tuple[dict[str, dict[str, Any]], Node]],
    out: list[FieldValue],
    refs: dict[str, Location],
) -> None:
    where = vnode.key_loc or vnode.loc
    parts = tuple(path.split("."))
    if not all(PARAM_NAME.match(p) for p in parts):
        raise BindingError(f"{path!r} is not a field path (names joined by dots)", where)
    try:
        info = resolve_field(msg_cls, parts, label)
    except InterfaceError as exc:
        raise BindingError(str(exc), where) from None
    value = vnode.value
    if isinstance(value, dict) and info.is_message:
        for sub, snode in value.items():
            field_values(msg_cls, label, f"{path}.{sub}", snode, tables, out, refs)
        return
    if isinstance(value, str):
        ref = _REF.match(value.strip())
        if ref:
            pname, column = ref.group(1), ref.group(2)
            if pname == "timeout":
                raise BindingError("$timeout cannot be a field's value: timeout is the action's own limit", vnode.loc)
            _check_column(pname, column, info, tables, vnode, f"{label} field {path}")
            refs.setdefault(pname, vnode.loc)
            out.append(FieldValue(path, info, vnode.loc, param=pname, column=column))
            return
        if TEMPLATE_REF.search(value):
            if not info.is_text:
                raise BindingError(
                    f"{label} field {path} is a {info.ros_type}: a ${{...}} text template fits only text fields"
                    " (write $name for a parameter's own value)",
                    vnode.loc,
                )
            for m in TEMPLATE_REF.finditer(value):
                _check_column(m.group(1), m.group(2), None, tables, vnode, f"{label} field {path}")
                refs.setdefault(m.group(1), vnode.loc)
            out.append(FieldValue(path, info, vnode.loc, template=value))
            return
        if value.startswith("$$"):
            value = value[1:]
    try:
        literal = convert(vnode.plain() if not isinstance(value, str) else value, info, from_text=False)
    except InterfaceError as exc:
        raise BindingError(f"{label} field {path}: {exc}", vnode.loc) from None
    out.append(FieldValue(path, info, vnode.loc, literal=literal))


def _check_column(
    pname: str,
    column: str | None,
    info: FieldInfo | None,
    tables: dict[str, tuple[dict[str, dict[str, Any]], Node]],
    vnode: Node,
    what: str,
) -> None:
    if column is None:
        return
    if pname not in tables:
        raise BindingError(f"${pname}.{column}: there is no table {pname!r} under tables:", vnode.loc)
    rows, tnode = tables[pname]
    for row, cols in rows.items():
        if column not in cols:
            raise BindingError(
                f"row {row!r} of table {pname!r} has no column {column!r} (used by {what})", tnode.value[row].loc
            )
        if info is not None:
            try:
                convert(cols[column], info, from_text=False)
            except InterfaceError as exc:
                raise BindingError(
                    f"table {pname!r} row {row!r} column {column!r} ({what}): {exc}", tnode.value[row].value[column].loc
                ) from None


def declared_params(n: Node | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if n is None or n.value is None:
        return out
    if not n.is_mapping:
        raise BindingError("params: must map parameter names to defaults", n.loc)
    for pname, pnode in n.value.items():
        if not PARAM_NAME.match(pname) or pname == "timeout":
            raise BindingError(f"{pname!r} cannot be a parameter name", pnode.key_loc or pnode.loc)
        v = pnode.value
        if isinstance(v, str) and v in _TYPE_WORDS:
            out[pname] = REQUIRED
        elif isinstance(v, dict):
            no_unknown(v, {"type", "default", "doc"}, f"parameter {pname!r}")
            out[pname] = v["default"].plain() if "default" in v else REQUIRED
        else:
            out[pname] = pnode.plain()
    return out
