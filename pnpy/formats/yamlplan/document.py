"""A whole YAML plan file: its top-level keys, its instances, and the plans they compile to.

Order of work for one plan: parse and check the YAML; read `data:`, `parameters:`,
`instances:` and `define:`; expand the instance (`${...}`, `for_each`, `use`); read the
declarations (`actions:`, `conditions:`, `outcomes:`); compile `steps:` from the `init` place
(falling off the end reaches the goal), add `raw:`, resolve gotos; emit into a PlanBuilder
with the choice points and `Plan.meta`; weave `rules:`; build; add the net-level warnings.
"""

from __future__ import annotations

import fnmatch
from pathlib import Path

import yaml

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.guards import internal_condition, is_atom
from pnpy.core.plan import ChoicePointSpec, Plan, PlanBuilder
from pnpy.core.plan_meta import ChoiceMeta, DefaultRule, LearningSpec, PlanMeta, StateSpec
from pnpy.exec_rules import Rule, parse_rules_file, parse_rules_node, weave
from pnpy.formats.pnml import plan_name_from_path
from pnpy.formats.yamlplan.checks import choice_runout_warnings
from pnpy.formats.yamlplan.choices import ChoiceRecord
from pnpy.formats.yamlplan.compiler import Compiler
from pnpy.formats.yamlplan.nodes import (
    Map,
    boolean,
    construct,
    did_you_mean,
    fail,
    is_null,
    kind,
    loc,
    mapping,
    sequence,
    text,
    text_list,
)
from pnpy.formats.yamlplan.raw_net import add_raw
from pnpy.formats.yamlplan.rulecheck import check_rules
from pnpy.formats.yamlplan.source import parse_yaml
from pnpy.formats.yamlplan.step_records import Vocabulary
from pnpy.formats.yamlplan.syntax import (
    LEARNING_KEYS,
    OUTCOME_KEYS,
    STATE_KEYS,
    TOP_LEVEL_KEYS,
    UNHANDLED_FAILURE,
    is_name,
)
from pnpy.formats.yamlplan.template import (
    Expander,
    Instance,
    instance_error,
    read_defines,
    read_instances,
)

DATA_SUFFIXES = (".data.yaml", ".data.yml")
"""Files with these endings hold template data, never a plan (tools should skip them)."""


def split_source(source: str) -> tuple[str, str | None]:
    """`tours.yaml#death` -> (`tours.yaml`, `death`); a plain path -> (path, None)."""
    head, sep, tail = source.rpartition("#")
    if sep and head and is_name(tail) and "/" not in tail:
        return head, tail
    return source, None


def read_document(data: bytes, file: str) -> Map:
    """The top-level mapping of a plan file, with its keys checked."""
    if file.endswith(DATA_SUFFIXES):
        raise PlanError("a data file (read by a plan's `data:` or `instances:`), not a plan", Location(file, 1, 1))
    root = parse_yaml(data, file)
    if root is None:
        raise PlanError("empty plan file", Location(file, 1, 1))
    if not isinstance(root, yaml.MappingNode):
        raise fail(f"the top level of a plan must be a mapping (plan:, steps:, ...), got {kind(root)}", root)
    doc = mapping(root, "the plan")
    doc.check_keys(TOP_LEVEL_KEYS, "the plan")
    return doc


def instances_of(data: bytes, source: str) -> tuple[Map, list[Instance]]:
    file, _ = split_source(source)
    doc = read_document(data, file)
    return doc, read_instances(doc, Path(file).parent)


def compile_plans(data: bytes, source: str, pick: str | None = None, every: bool = False) -> list[Plan]:
    """The plans of a file: all of them (`every`), the one named by `#name` or `pick`, or
    the only one; a template asked for one plan without a name is an error."""
    file, wanted = split_source(source)
    wanted = pick or wanted
    doc, found = instances_of(data, file)
    all_instances = found
    names = [i.name for i in found if i.name is not None]
    if wanted is not None:
        if not names:
            raise PlanError(
                f"{file} is not a template (it has no `instances:`), so #{wanted} names nothing", Location(file)
            )
        if wanted not in names:
            raise fail(
                f"no instance {wanted!r} in this template{did_you_mean(wanted, names)}; it has {', '.join(names)}",
                doc.key_node("instances"),
            )
        found = [i for i in found if i.name == wanted]
    elif not every and len(found) > 1:
        raise fail(
            f"this file defines {len(found)} plans ({', '.join(names)}): load one as {file}#NAME",
            doc.key_node("instances"),
        )
    defines = read_defines(doc)
    _check_distinct_names(doc, all_instances, defines, file)
    plans: list[Plan] = []
    for instance in found:
        try:
            expanded = Expander(defines).document(doc, instance.env)
            plans.append(compile_plan(expanded, instance, file))
        except PlanError as exc:
            raise instance_error(exc, instance.name) from None
    return plans


def _check_distinct_names(doc: Map, instances: list[Instance], defines: dict[str, yaml.Node], file: str) -> None:
    """Two instances of a template must make plans of different names, whichever instance
    is loaded (only `plan:` is expanded for this, so picking one instance stays cheap)."""
    if len(instances) < 2:
        return
    node = doc.get("plan")
    seen: dict[str, str | None] = {}
    for instance in instances:
        if node is None:
            name = instance.name or plan_name_from_path(file)
        else:
            try:
                name = text(Expander(defines).expand(node, instance.env), "`plan:`")
            except PlanError as exc:
                raise instance_error(exc, instance.name) from None
        if name in seen:
            raise fail(
                f"instances {seen[name]!r} and {instance.name!r} both make plan {name!r}: put ${{instance}} in `plan:`",
                node or doc.node,
            )
        seen[name] = instance.name


def compile_plan(doc: Map, instance: Instance, file: str) -> Plan:
    base = Path(file).parent
    name = _plan_name(doc, instance, file)
    vocabulary = _vocabulary(doc)
    c = Compiler(file, base, Path(file).is_file(), vocabulary)
    steps, raw = doc.get("steps"), doc.get("raw")
    if steps is None and raw is None:
        raise fail("a plan needs `steps:` (or a `raw:` net)", doc.node)
    if steps is not None:
        items = sequence(steps, "`steps:`")
        if not items:
            raise fail("`steps:` is empty", steps)
        c.init = c.net.place("init", loc(doc.key_node("steps")), marking=1)
        end = c.steps(steps, c.init)
        if end is not None:
            declared = (vocabulary.outcomes or {}).get("goal") or []
            where = loc(items[-1])
            c.net.join(end, c.outcome_place("goal", declared[0] if declared else None, where), where)
    if raw is not None:
        add_raw(c, raw)
    c.resolve_gotos()
    _check_label_clashes(c)
    builder = PlanBuilder(name, file)
    place_ids, transition_ids = c.net.emit(builder)
    index = {h: builder.net.transition(tid) for h, tid in transition_ids.items()}
    builder.choice_points = [_spec(r, place_ids, index) for r in c.choices]
    builder.meta = _meta(doc, c, instance, vocabulary, place_ids)
    _weave_rules(doc, builder, base, vocabulary)
    plan = builder.build()
    plan.warnings.extend(choice_runout_warnings(plan))
    return plan


# -- declarations -------------------------------------------------------------------------


def _plan_name(doc: Map, instance: Instance, file: str) -> str:
    node = doc.get("plan")
    if node is None:
        return instance.name or plan_name_from_path(file)
    name = text(node, "`plan:`")
    if any(ch.isspace() for ch in name) or "#" in name or "/" in name:
        raise fail(f"plan name {name!r} must be one word (no blanks, / or #)", node)
    return name


def _vocabulary(doc: Map) -> Vocabulary:
    v = Vocabulary()
    node = doc.get("actions")
    if node is not None:
        v.actions = {}
        if isinstance(node, yaml.MappingNode):
            for action, value in mapping(node, "`actions:`").items():
                v.actions[action] = (
                    None if is_null(value) else [w for w, _ in text_list(value, f"the parameters of {action!r}")]
                )
        else:
            v.actions = {w: None for w, _ in text_list(node, "`actions:`")}
    node = doc.get("conditions")
    if node is not None:
        v.conditions = []
        for atom, item in text_list(node, "`conditions:`"):
            if not is_atom(atom) or internal_condition(atom) is not None:
                raise fail(f"{atom!r} is not an external condition name", item)
            v.conditions.append(atom)
    node = doc.get("outcomes")
    if node is not None:
        m = mapping(node, "`outcomes:`")
        m.check_keys(OUTCOME_KEYS, "`outcomes:`")
        v.outcomes = {}
        for key, value in m.items():
            words = text_list(value, f"`outcomes: {key}:`")
            for word, item in words:
                if not is_name(word):
                    raise fail(f"outcome {word!r} must be a word (letters, digits, _ -)", item)
            v.outcomes[key] = [w for w, _ in words]
    return v


def _check_label_clashes(c: Compiler) -> None:
    for option in c.once_places:
        for suffix in ("_available", "_done"):
            if option + suffix in c.labels:
                raise fail(
                    f"label {option + suffix!r} is also a place of the `once` option {option!r}",
                    c.labels[option + suffix][1],
                )


# -- what the plan carries for other layers -----------------------------------------------


def _spec(r: ChoiceRecord, place_ids: dict[int, str], index: dict[int, int]) -> ChoicePointSpec:
    return ChoicePointSpec(
        name=r.name,
        options={name: (index[t],) for name, t in r.options.items()},
        default=r.default,
        location=r.location,
        meta=ChoiceMeta(
            place=place_ids[r.place],
            default_rules=tuple(DefaultRule(g, option) for g, option in r.rule),
            once_places={o: (place_ids[a], place_ids[d]) for o, (a, d) in r.once.items()},
            otherwise=r.otherwise,
            option_actions=dict(r.actions),
        ),
    )


def _meta(doc: Map, c: Compiler, instance: Instance, v: Vocabulary, place_ids: dict[int, str]) -> PlanMeta:
    meta = PlanMeta(format="yaml", labels={n: place_ids[h] for n, (h, _) in c.labels.items()})
    if doc.get("description") is not None:
        meta.description = text(doc["description"], "`description:`")
    meta.actions = v.actions
    meta.conditions = v.conditions
    meta.outcomes = v.outcomes
    meta.instance = instance.name
    meta.parameters = {k: construct(n) for k, n in instance.values.items()}
    meta.subplan_files = dict(c.subplan_files)
    if doc.get("unhandled_failure") is not None:
        meta.unhandled_failure = _unhandled_failure(doc["unhandled_failure"])
    meta.state = _state(doc.get("state"), c, place_ids)
    if doc.get("learning") is not None and not is_null(doc["learning"]):
        meta.learning = _learning(doc["learning"], meta.state, meta.conditions, [ch.name for ch in c.choices])
    return meta


def _unhandled_failure(node: yaml.Node) -> str:
    """`unhandled_failure: fail | wait` (docs/semantics.md §4)."""
    word = text(node, "`unhandled_failure:`")
    if word not in UNHANDLED_FAILURE:
        raise fail(f"`unhandled_failure:` is {' or '.join(UNHANDLED_FAILURE)}, not {word!r}", node)
    return word


def _learning(node: yaml.Node, state: StateSpec, conditions: list[str] | None, choice_names: list[str]) -> LearningSpec:
    """The learning layer's MDP vocabulary: actions, state features (visited flags and declared
    conditions), initial action, horizon, the actions whose engagement is the reward, and the
    choice points the learner decides (the others follow the plan's defaults)."""
    m = mapping(node, "`learning:`")
    m.check_keys(LEARNING_KEYS, "`learning:`")
    actions: list[str] | None = None
    features: list[str] | None = None
    feature_conditions: list[str] = []
    feature_last: list[tuple[str, ...]] = []
    level = True
    initial: str | None = None
    choices: list[str] | None = None
    reward: list[str] | None = None
    horizon: int | None = None
    if m.get("actions") is not None:
        actions = [word for word, _ in text_list(m["actions"], "`learning: actions:`")]
    if m.get("features") is not None:
        features = []
        listed = m["features"]
        items = [listed] if isinstance(listed, yaml.ScalarNode) else sequence(listed, "`learning: features:`")
        for item in items:
            if isinstance(item, yaml.MappingNode):
                feature_last.append(tuple(_last_feature(item, actions)))
                continue
            word = text(item, "each entry of `learning: features:`")
            matches = [o for o in state.visited if fnmatch.fnmatchcase(o, word)]
            if matches:
                features.extend(state.visited[o] for o in matches if state.visited[o] not in features)
            elif conditions is not None and word in conditions:
                if word not in feature_conditions:
                    feature_conditions.append(word)
            else:
                known = list(state.visited) + list(conditions or ())
                raise fail(
                    f"`learning: features:` {word!r} matches no `once` option and no declared condition"
                    f"{did_you_mean(word, known)}",
                    item,
                )
    if m.get("level") is not None:
        level = boolean(m["level"], "`learning: level:`")
    if m.get("initial") is not None:
        initial = text(m["initial"], "`learning: initial:`")
        if actions is not None and initial not in actions:
            raise fail(f"`learning: initial:` {initial!r} is not one of the learning actions", m["initial"])
    if m.get("choices") is not None:
        choices = []
        for word, item in text_list(m["choices"], "`learning: choices:`"):
            if word not in choice_names:
                hint = did_you_mean(word, choice_names)
                raise fail(f"`learning: choices:` {word!r} is not a choice point of this plan{hint}", item)
            if word not in choices:
                choices.append(word)
    if m.get("reward") is not None:
        reward = []
        for word, item in text_list(m["reward"], "`learning: reward:`"):
            matches = [a for a in actions if fnmatch.fnmatchcase(a, word)] if actions is not None else [word]
            if not matches:
                raise fail(f"`learning: reward:` {word!r} matches no learning action{did_you_mean(word, actions or [])}", item)
            reward.extend(a for a in matches if a not in reward)
    if m.get("horizon") is not None:
        value = construct(m["horizon"])
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise fail("`learning: horizon:` must be a positive integer", m["horizon"])
        horizon = value
    return LearningSpec(
        actions=None if actions is None else tuple(actions),
        features=None if features is None else tuple(features),
        feature_conditions=tuple(feature_conditions),
        feature_last=tuple(feature_last),
        level=level,
        initial=initial,
        choices=None if choices is None else tuple(choices),
        reward=None if reward is None else tuple(reward),
        horizon=horizon,
    )


def _last_feature(node: yaml.MappingNode, actions: list[str] | None) -> list[str]:
    """`{last: GLOB}`: which of the matching learning actions started last (e.g. where the
    robot stands: `last: gotoExhibit_*`); needs `learning: actions:` before `features:`."""
    m = mapping(node, "a `learning: features:` entry")
    m.check_keys(("last",), "a `learning: features:` entry")
    glob = text(m["last"], "`last:`")
    if actions is None:
        raise fail("`last:` features need `learning: actions:` (declared before `features:`)", node)
    matches = [a for a in actions if fnmatch.fnmatchcase(a, glob)]
    if not matches:
        raise fail(f"`last:` {glob!r} matches no learning action{did_you_mean(glob, actions)}", m["last"])
    return matches


def _state(node: yaml.Node | None, c: Compiler, place_ids: dict[int, str]) -> StateSpec:
    """The learning layer's state features: named places, conditions, visited flags."""
    state = StateSpec()
    visited = True
    if node is not None and not is_null(node):
        m = mapping(node, "`state:`")
        m.check_keys(STATE_KEYS, "`state:`")
        if m.get("places") is not None:
            for word, item in text_list(m["places"], "`state: places:`"):
                state.places[word] = place_ids[c.target(word, item)]
        if m.get("conditions") is not None:
            for atom, item in text_list(m["conditions"], "`state: conditions:`"):
                declared = c.vocabulary.conditions
                if declared is not None and atom not in declared:
                    raise fail(f"unknown condition {atom!r}{did_you_mean(atom, declared)} (see `conditions:`)", item)
                state.conditions.append(atom)
        if m.get("visited") is not None:
            visited = boolean(m["visited"], "`state: visited:`")
    if visited:
        state.visited = {o: place_ids[done] for o, (_, done) in c.once_places.items()}
    return state


def _weave_rules(doc: Map, builder: PlanBuilder, base: Path, vocabulary: Vocabulary) -> None:
    """Execution rules (`rules:` inline, `rules_file:` beside the plan), checked against the
    plan's declarations like its steps, then woven into the net."""
    inline, file_node = doc.get("rules"), doc.get("rules_file")
    if inline is None and file_node is None:
        return
    rules: list[Rule] = []
    if inline is not None:
        rules.extend(parse_rules_node(inline, builder.source))
    if file_node is not None:
        name = text(file_node, "`rules_file:`")
        path = base / name
        if not path.is_file():
            raise fail(f"no rules file {str(path)!r}", file_node)
        rules.extend(parse_rules_file(path))
    check_rules(rules, vocabulary)
    weave(builder, rules)
