"""A scene's [render] table: how the scene is drawn, by `dlac render`, `dlac export` and
`dlac view`, and the named variants that `dlac regress` checks (each against its own golden
image, <scene>.<variant>.png).

    [render]                      # every key optional
    size = "800x500"              # WIDTHxHEIGHT in pixels (default 1600x1000, as `dlac render`)
    map = false                   # as `dlac render --map`
    comb = false                  # as `dlac render --comb`
    max_panels = 12               # as `dlac render --max-panels`
    choose = "energy"             # as `dlac render --choose` ("energy", "limit" or "two_sided")
    include_rejected = false      # as `dlac render --include-rejected` (or [candidates]'s)
    [render.variants]             # more renders of the same scene: a name -> the keys above
    map_comb = { map = true, comb = true, size = "1000x625" }

The plain render (the table's own keys) is the variant named "" (golden <scene>.png); a
variant inherits every key it does not set.  Every key is checked; an error names the key
and the file.

What each command takes from the table (a flag given on the command line overrides the key;
`resolve` does it):

    dlac render       every key (--variant NAME: a named variant instead of the plain render)
    dlac export       size (--format png), choose and include_rejected (every format)
    dlac view         size (the window), map and comb (shown from the start)

The scene's top-level `units` key (UNITS, default "mm") gives the length unit of its
coordinates: SVG and DXF files are drawn to scale in it (explorer.model.drawing).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

from ..model.errors import InputError, LimitError
from ..model.numbers import quote

SIZE_RE = re.compile(r"^\s*(\d+)\s*[xX\u00d7]\s*(\d+)\s*$")
MIN_SIZE, MAX_SIZE = 200, 8192
DEFAULT_SIZE = (1600, 1000)
RENDER_KEYS = {"size", "map", "comb", "max_panels", "choose", "include_rejected", "variants"}
OPTION_KEYS = ("size", "map", "comb", "max_panels", "choose", "include_rejected")
UNITS = ("mm", "cm", "m", "in", "ft")          # a scene's `units`: explorer.model.drawing.UNIT_SCALE
DEFAULT_UNITS = "mm"
CHOICES = ("energy", "limit", "two_sided")
VARIANT_KEYS = RENDER_KEYS - {"variants"}
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]*$")


def parse_size(text, what: str = "--size") -> tuple[int, int]:
    """'WIDTHxHEIGHT' -> (w, h), each side MIN_SIZE..MAX_SIZE pixels."""
    m = SIZE_RE.match(text if isinstance(text, str) else "")
    if not m:
        raise InputError(f"{what} must be WIDTHxHEIGHT in pixels, like 1600x1000, got {quote(text)}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (MIN_SIZE <= w <= MAX_SIZE and MIN_SIZE <= h <= MAX_SIZE):
        raise LimitError(f"{what} {w}x{h}: each side must be between {MIN_SIZE} and {MAX_SIZE} pixels")
    return w, h


@dataclass(frozen=True)
class RenderVariant:
    """One render of a scene: its name ("" for the plain one) and `dlac render`'s options."""
    name: str = ""
    size: tuple[int, int] = DEFAULT_SIZE
    map: bool = False
    comb: bool = False
    max_panels: int = 12
    choose: str = "energy"
    include_rejected: bool = False
    given: frozenset = field(default=frozenset(), compare=False)   # the keys the scene sets

    @property
    def suffix(self) -> str:
        """'' or '.<name>': the golden of a scene's variant is <scene><suffix>.png."""
        return f".{self.name}" if self.name else ""

    def flags(self) -> str:
        """The variant as `dlac render` options."""
        out = [f"--size {self.size[0]}x{self.size[1]}"]
        out += ["--map"] if self.map else []
        out += ["--comb"] if self.comb else []
        out += [f"--max-panels {self.max_panels}"] if self.max_panels != 12 else []
        out += [f"--choose {self.choose}"] if self.choose != "energy" else []
        out += ["--include-rejected"] if self.include_rejected else []
        return " ".join(out)


def _options(table: dict, base: RenderVariant, where: str, keys) -> RenderVariant:
    bad = set(table) - set(keys)
    if bad:
        raise InputError(f"{where}: unknown key '{sorted(bad)[0]}' (known: {', '.join(sorted(keys))})")
    out = replace(base, given=base.given | (set(table) & set(OPTION_KEYS)))
    if "size" in table:
        out = replace(out, size=parse_size(table["size"], f"{where}: 'size'"))
    for key in ("map", "comb", "include_rejected"):
        if key in table:
            if not isinstance(table[key], bool):
                raise InputError(f"{where}: '{key}' must be true or false, got {quote(table[key])}")
            out = replace(out, **{key: table[key]})
    if "max_panels" in table:
        k = table["max_panels"]
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise InputError(f"{where}: 'max_panels' must be an integer >= 1, got {quote(k)}")
        out = replace(out, max_panels=k)
    if "choose" in table:
        if table["choose"] not in CHOICES:
            raise InputError(f"{where}: 'choose' must be one of {', '.join(CHOICES)}, got {quote(table['choose'])}")
        out = replace(out, choose=table["choose"])
    return out


def parse_render(table, where: str = "<scene>") -> tuple[RenderVariant, ...]:
    """The [render] table -> the scene's variants, the plain one first."""
    if table is None:
        return (RenderVariant(),)
    if not isinstance(table, dict):
        raise InputError(f"{where}: 'render' must be a table ([render])")
    plain = _options(table, RenderVariant(), f"{where}: [render]", RENDER_KEYS)
    variants = table.get("variants", {})
    if not isinstance(variants, dict):
        raise InputError(f"{where}: [render] 'variants' must be a table of name = {{ options }}")
    out = [plain]
    for name, opts in variants.items():
        if not NAME_RE.match(name):
            raise InputError(f"{where}: [render.variants] name {quote(name)} must be letters, digits, '_' or '-'")
        if not isinstance(opts, dict):
            raise InputError(f"{where}: [render.variants] '{name}' must be a table, like {{ map = true }}")
        out.append(replace(_options(opts, plain, f"{where}: [render.variants] '{name}'", VARIANT_KEYS),
                           name=name))
    return tuple(out)


def resolve(variant: RenderVariant, **flags) -> RenderVariant:
    """The variant with the command line's flags laid over it: a flag that is None was not
    given (the scene's key, else the default, holds); size may be 'WxH' text (checked here)."""
    bad = set(flags) - set(OPTION_KEYS)
    if bad:
        raise TypeError(f"unknown render option {sorted(bad)[0]!r}")
    given = {k: v for k, v in flags.items() if v is not None}
    if isinstance(given.get("size"), str):
        given["size"] = parse_size(given["size"])
    return replace(variant, **given)


def pick(variants, name: str | None, where: str = "<scene>") -> RenderVariant:
    """The variant called name ("" or None: the plain render)."""
    for v in variants:
        if v.name == (name or ""):
            return v
    known = ", ".join(v.name for v in variants if v.name) or "none"
    raise InputError(f"{where}: no render variant {name!r} in [render.variants] (known: {known})")


def parse_units(value, where: str = "<scene>") -> str:
    """A scene's top-level `units` (the length unit of its coordinates)."""
    if value is None:
        return DEFAULT_UNITS
    if value not in UNITS:
        raise InputError(f"{where}: 'units' must be one of {', '.join(UNITS)}, got {value!r}")
    return value
