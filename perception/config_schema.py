"""``courtside config``: the configuration reference, generated from the config dataclasses.

Each field's row is its dotted key, its type, its default and its doc: the comment beside the field (and
the comment block just above it) in the dataclass source. ``docs/config.md`` is this module's
``--schema --markdown`` output; a test keeps it fresh.

    courtside config --schema            # the table, plain text
    courtside config --schema --json     # one object per field
    courtside config --schema --markdown > docs/config.md
    courtside config --config pose-recorded   # the effective runtime config of a YAML, as YAML
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import io
import json
import sys
import textwrap
import tokenize
from dataclasses import dataclass

import yaml

from perception.config import CHECKPOINT_OWNED, TRAINING_ONLY, CourtsideConfig, load_config, to_dict
from perception.config_train import TrainingConfig
from perception.jsonout import dumps
from perception.pose.config import PriorConfig, UnsupConfig

__all__ = ["FieldDoc", "schema", "render_text", "render_markdown", "field_docs", "add_arguments", "run"]

# (title, root dataclass, key prefix, who reads it)
ROOTS = (
    ("Runtime config", CourtsideConfig, "", "`serve --config`, `demo --config`, `eval ... --config`"),
    ("Training: `courtside train detector --config`", TrainingConfig, "", "`train detector --config`"),
    ("Training: `courtside train pose` (set by its flags)", UnsupConfig, "pose.unsup", "`train pose` flags"),
    ("Training: the pose prior of `courtside train pose`", PriorConfig, "pose.prior", "`train pose` flags"),
)


@dataclass
class FieldDoc:
    """One leaf field of a config dataclass."""

    section: str  # the ROOTS title it belongs to
    key: str  # dotted, e.g. "detection.geometric.margin_m"
    type: str
    default: object  # YAML-able
    doc: str
    owner: str  # "runtime" | "checkpoint" (a runtime YAML may not set it) | "training"


def _unbalanced(text: str) -> bool:
    return text.count("(") > text.count(")") or text.rstrip().endswith(("|", ",", ":"))


def field_docs(cls: type) -> dict[str, str]:
    """Field name -> the comment block above it plus its inline comment (continued on the next comment
    lines while its parentheses are open or it ends with ``|``)."""
    src = textwrap.dedent(inspect.getsource(cls))
    names = {f.name for f in dataclasses.fields(cls)}
    docs: dict[str, str] = {}
    block: list[str] = []
    last: str | None = None  # the field whose inline comment may continue
    line_of_code = -1
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type == tokenize.COMMENT:
            text = tok.string.lstrip("#").strip().strip("-").strip()
            if tok.start[0] == line_of_code and last is not None:
                docs[last] = f"{docs[last]} — {text}" if docs[last] else text
            elif last is not None and _unbalanced(docs[last]):
                docs[last] += " " + text
            else:
                last = None
                block.append(text)
        elif tok.type == tokenize.NAME and tok.start[1] == 4 and tok.string in names:
            docs[tok.string] = " ".join(b for b in block if b)
            block, last, line_of_code = [], tok.string, tok.start[0]
        elif tok.type == tokenize.NAME and tok.start[1] == 4:
            block, last = [], None  # a method or a class attribute: its comments are not a field's
    return {k: " ".join(v.split()) for k, v in docs.items()}


def _owner(key: str, section_is_training: bool) -> str:
    if section_is_training or any(key == t or key.startswith(t + ".") for t in TRAINING_ONLY):
        return "training"
    if any(key == o or key.startswith(o + ".") for o in CHECKPOINT_OWNED):
        return "checkpoint"
    return "runtime"


def _walk(title: str, cls: type, prefix: str, training: bool) -> list[FieldDoc]:
    rows = []
    docs = field_docs(cls)
    defaults = to_dict(cls())
    for f in dataclasses.fields(cls):
        key = f"{prefix}.{f.name}" if prefix else f.name
        sub = f.default_factory() if f.default_factory is not dataclasses.MISSING else None
        if sub is not None and dataclasses.is_dataclass(sub):
            rows.extend(_walk(title, type(sub), key, training))
            continue
        default = defaults[f.name]
        rows.append(FieldDoc(title, key, str(f.type), list(default) if isinstance(default, tuple) else default,
                             docs.get(f.name, ""), _owner(key, training)))
    return rows


def schema() -> list[FieldDoc]:
    """Every leaf field of the runtime and training configs."""
    return [row for title, cls, prefix, _ in ROOTS for row in _walk(title, cls, prefix, cls is not CourtsideConfig)]


def _cell(v: object) -> str:
    return json.dumps(v)


def render_text(rows: list[FieldDoc]) -> str:
    """A plain table: key, type, default, owner, doc."""
    out, section = [], None
    for r in rows:
        if r.section != section:
            section = r.section
            out.append(f"\n{section}")
        owner = "" if r.owner == "runtime" else f" [{r.owner}]"
        out.append(f"  {r.key}: {r.type} = {_cell(r.default)}{owner}  {r.doc}".rstrip())
    return "\n".join(out).lstrip("\n") + "\n"


def render_markdown(rows: list[FieldDoc]) -> str:
    """docs/config.md: one table per section."""
    readers = {title: who for title, _, _, who in ROOTS}
    out = ["# Configuration reference", "",
           "Generated from the config dataclasses by `courtside config --schema --markdown > docs/config.md`; "
           "`tests/perception/test_config_schema.py` fails when it is stale. Do not edit by hand.", "",
           "A runtime YAML (`serve --config FILE`, `demo --config`, the presets in `perception/presets/`) sets "
           "any **runtime** field; unknown keys are refused with the key named. Fields marked **checkpoint** are "
           "stored in the network's checkpoint, whose values win: a runtime YAML that sets one is refused (set "
           "it when training). **training** fields are read only by the `train` commands.", ""]
    section = None
    for r in rows:
        if r.section != section:
            section = r.section
            out += ["", f"## {section}", "", f"Read by {readers[section]}.", "",
                    "| key | type | default | owner | doc |", "|---|---|---|---|---|"]
        doc = r.doc.replace("|", "\\|")
        kind = r.type.replace("|", "\\|")  # a union type's bar is not a column
        out.append(f"| `{r.key}` | `{kind}` | `{_cell(r.default)}` | {r.owner} | {doc} |")
    return "\n".join(out) + "\n"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--schema", action="store_true", help="list every config field: key, type, default, doc")
    parser.add_argument("--markdown", action="store_true", help="with --schema: the docs/config.md page")
    parser.add_argument("--config", default=None, help="without --schema: print this runtime YAML (or preset) "
                        "with every default filled in")
    parser.add_argument("--json", action="store_true", help="JSON output")


def run(args: argparse.Namespace) -> int:
    if not args.schema:
        cfg = json.loads(json.dumps(to_dict(load_config(args.config))))  # tuples as lists, for YAML
        print(dumps(cfg) if args.json else yaml.safe_dump(cfg, sort_keys=False), end="\n" if args.json else "")
        return 0
    rows = schema()
    if args.json:
        print(dumps([dataclasses.asdict(r) for r in rows]))
    else:
        sys.stdout.write(render_markdown(rows) if args.markdown else render_text(rows))
    return 0
