"""Writes the parts of ``python/plastr/_core.pyi`` that follow from the core's field
tables (``plastr._core.field_tables()``): each table class's constructor, attributes and
the methods the table gives it, World's effect keywords and attributes, and
``generate_scenario``'s keywords. Each part lies between ``# <fields NAME>`` and
``# </fields NAME>``; the rest of the stub is hand-written.

Usage: ``python scripts/stub_fields.py`` (rewrite the stub) or ``--check`` (exit 1 and
show the difference when the stub is not what the tables give; tests/test_fields.py).
"""

from __future__ import annotations

import difflib
import re
import sys
from pathlib import Path
from typing import Any, Dict, List

from plastr import _core

STUB = Path(__file__).resolve().parent.parent / "python" / "plastr" / "_core.pyi"


def _default(v: Any) -> str:
    if isinstance(v, str):
        return f'"{v}"'  # as ruff format writes it
    return repr(tuple(v)) if isinstance(v, (tuple, list)) else repr(v)


def _params(table: List[Dict[str, Any]], indent: str, optional: bool = False) -> List[str]:
    if optional:  # None: the preset's value
        return [f"{indent}{f['name']}: Optional[{f['kind']}] = None," for f in table]
    return [f"{indent}{f['name']}: {f['kind']} = {_default(f['default'])}," for f in table]


def _properties(table: List[Dict[str, Any]]) -> List[str]:
    out = []
    for f in table:
        out += ["    @property", f"    def {f['name']}(self) -> {f['kind']}: ..."]
    return out


def _class(table: List[Dict[str, Any]], ret: str) -> List[str]:
    return [
        "    __signature__: ClassVar[inspect.Signature]",
        "    def __new__(",
        "        cls,",
        *_params(table, "        "),
        f"    ) -> {ret}: ...",
        *_properties(table),
        "    def as_dict(self) -> Dict[str, Any]: ...",
        f"    def replace(self, **changes: Any) -> {ret}: ...",
        "    def __eq__(self, value: object, /) -> bool: ...",
        "    def __hash__(self) -> int: ...",
        "    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]: ...",
    ]


def _planner(table: List[Dict[str, Any]], own: List[str], ret: str) -> List[str]:
    """A sampling planner's constructor (the table's keywords, then ``own``) and the
    table's attributes; the planner's other methods are hand-written."""
    return [
        "    __signature__: ClassVar[inspect.Signature]",
        "    def __new__(",
        "        cls,",
        "        *,",
        *_params(table, "        "),
        *(f"        {p}," for p in own),
        f"    ) -> {ret}: ...",
        *_properties(table),
    ]


def parts() -> Dict[str, List[str]]:
    """Each generated part of the stub by name, as lines."""
    t = _core.field_tables()
    # the world's settings: its model's processes (b is its trowel's), its camera's
    # errors and its seed; its attributes: every field of its model and camera
    processes = [f for f in t["Model"] if f["name"] != "b"]
    seed = {"name": "seed", "kind": "int"}
    return {
        "Model": _class(t["Model"], "Model"),
        "Trowel": _class(t["Trowel"], "Trowel"),
        "Loop": _class(t["Loop"], "Self"),
        "Pi2": _planner(t["Pi2"], ["threads: Optional[int] = None", "preset: Optional[str] = None"], "Pi2"),
        "Elites": _planner(t["Elites"], ["threads: Optional[int] = None", "off: Sequence[str] = ()"], "Elites"),
        "World.__new__": [
            "    def __new__(",
            "        cls,",
            "        scene: Scene,",
            "        surface: str = ...,",
            "        *,",
            *_params([*processes, *t["CameraErrors"], seed], "        ", optional=True),
            "    ) -> World: ...",
        ],
        "World.effects": _properties([*t["Model"], *t["CameraErrors"]]),
        "generate_scenario": [
            "def generate_scenario(",
            "    seed: int,",
            *_params(t["ScenarioSpec"], "    "),
            ") -> Tuple[ElevationMap, _Area]: ...",
            "",  # as ruff format leaves it
        ],
    }


def render(text: str) -> str:
    """``text`` (the stub) with every generated part rewritten."""
    for name, lines in parts().items():
        pattern = re.compile(
            rf"^(?P<indent> *)# <fields {re.escape(name)}>\n.*?^(?P=indent)# </fields {re.escape(name)}>\n",
            re.S | re.M,
        )
        match = pattern.search(text)
        if match is None:
            raise SystemExit(f"{STUB}: no '# <fields {name}>' … '# </fields {name}>' part")
        ind = match.group("indent")
        body = "".join(line + "\n" for line in lines)
        text = text[: match.start()] + f"{ind}# <fields {name}>\n{body}{ind}# </fields {name}>\n" + text[match.end() :]
    return text


def main(argv: List[str]) -> int:
    old = STUB.read_text()
    new = render(old)
    if "--check" in argv:
        if new != old:
            sys.stdout.writelines(difflib.unified_diff(old.splitlines(True), new.splitlines(True), str(STUB), "tables"))
            print("\nthe stub is not what the field tables give: run python scripts/stub_fields.py")
            return 1
        return 0
    if new != old:
        STUB.write_text(new)
        print(f"wrote {STUB}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
