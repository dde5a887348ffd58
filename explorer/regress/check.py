"""Render regression tests of scenes: render each scene's variants offscreen, compare them with
golden PNGs and the numbers behind them with a golden JSON, write a diff image per failure.

    GOLDEN/<scene>.png, GOLDEN/<scene>.<variant>.png    one per render variant ([render] table)
    GOLDEN/<scene>.json                                 the numbers (explorer.regress.numbers)

A scene fails when a variant's share of differing pixels exceeds the tolerance, when a number
changed by more than rtol (named even below the pixel tolerance), or when a golden is missing.
Failures leave OUT/<scene>[.variant].new.png, OUT/<scene>[.variant].diff.png (differing pixels
red over a faded golden) and OUT/<scene>.new.json.  Renders are deterministic on one GL driver:
the same PNG bytes in every process (encode_png writes no metadata).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io.atomic import write_bytes_atomic
from ..io.builtin import builtin_scenes, resolve_scene
from ..io.render_spec import RenderVariant
from ..io.scene import Scene, load_scene
from ..model.errors import InputError
from ..pipeline.solve import solve_problems
from ..figure import FigureOptions, encode_png, render_scene
from .images import THRESHOLD, TOLERANCE, diff_image, differing_share, load_png
from .numbers import RTOL, compare_numbers, scene_numbers, summarise

PASS, FAIL, MISSING, UPDATED, UNCHANGED = "pass", "fail", "missing", "updated", "unchanged"


@dataclass(frozen=True)
class Settings:
    golden: Path
    out: Path = Path("dlac-regress")
    tolerance: float = TOLERANCE
    threshold: int = THRESHOLD
    rtol: float = RTOL
    backend: str = "numpy"
    update_hint: str = "dlac regress --update"       # what writes the goldens, for the messages


@dataclass
class VariantResult:
    id: str                              # <scene>[.variant]: the golden's stem
    variant: RenderVariant
    status: str
    share: float | None = None           # of differing pixels (None: no golden to compare)
    golden: Path | None = None
    new: Path | None = None              # written on failure
    diff: Path | None = None             # written on failure when a golden exists
    note: str = ""


@dataclass
class SceneResult:
    name: str
    path: str
    status: str
    variants: list[VariantResult] = field(default_factory=list)
    numbers: list[str] = field(default_factory=list)     # numeric differences
    numbers_golden: Path | None = None
    numbers_missing: bool = False
    message: str = ""

    @property
    def failed(self) -> bool:
        return self.status in (FAIL, MISSING)

    def to_dict(self) -> dict:
        s = lambda p: None if p is None else str(p)  # noqa: E731
        return {"scene": self.name, "path": self.path, "status": self.status, "message": self.message,
                "numbers": self.numbers, "numbers_missing": self.numbers_missing,
                "variants": [{"id": v.id, "variant": v.variant.name, "status": v.status, "share": v.share,
                              "size": list(v.variant.size), "golden": s(v.golden), "new": s(v.new),
                              "diff": s(v.diff), "note": v.note} for v in self.variants]}


# ---------------------------------------------------------------------------------------------
# scenes
# ---------------------------------------------------------------------------------------------

def scene_files(paths) -> list[Path]:
    """The scene files of the arguments: files as given, folders by their *.toml (sorted),
    names of built-in scenes (explorer.io.builtin).  Two scenes of one name would share
    goldens: a DLACError."""
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(p.glob("*.toml"))
            if not found:
                raise InputError(f"{p}: no scene (*.toml) in this folder")
            out += found
        elif p.is_file():
            out.append(p)
        elif "/" not in str(p) and str(p).removesuffix(".toml") in builtin_scenes():
            out.append(resolve_scene(p))                    # a built-in scene by name
        else:
            raise InputError(f"{p}: no such scene file or folder, and not a built-in scene")
    seen: dict[str, Path] = {}
    for p in out:
        if p.stem in seen and seen[p.stem].resolve() != p.resolve():
            raise InputError(f"two scenes named {p.stem!r} ({seen[p.stem]} and {p}) would share one golden")
        seen[p.stem] = p
    return list(dict.fromkeys(seen.values()))


def render_variants(scene: Scene, ctx, backend: str = "numpy", variants=None):
    """Solve the scene (once per choice criterion and candidate set the variants ask for) and
    render each variant as `dlac render` does: (families of the first variant, [(variant, pixels)])."""
    solved: dict = {}
    scene_rejected = bool(scene.candidates.get("include_rejected", False))
    out, first = [], None
    for v in variants or scene.render:
        key = (v.choose, v.include_rejected or scene_rejected)
        if key not in solved:
            solved[key] = (solve_problems(scene.problems, backend=backend, criterion=key[0], all_n=key[1])
                           if len(scene.problems) else [])
        families = solved[key]
        first = families if first is None else first
        opts = FigureOptions(map=v.map, comb=v.comb, backend=backend, max_panels=v.max_panels)
        out.append((v, render_scene(scene, families, opts, v.size, ctx)))
    return first or [], out


# ---------------------------------------------------------------------------------------------
# checking and updating
# ---------------------------------------------------------------------------------------------

def _json_bytes(doc: dict) -> bytes:
    return (json.dumps(doc, indent=1, sort_keys=True, allow_nan=True) + "\n").encode()


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read golden numbers {path}: {e}") from None


def check_image(id_: str, pixels: np.ndarray, settings: Settings, variant: RenderVariant = RenderVariant()
                ) -> VariantResult:
    """Compare one render with GOLDEN/<id>.png; on failure write OUT/<id>.new.png and .diff.png."""
    golden = settings.golden / f"{id_}.png"
    res = VariantResult(id_, variant, PASS, golden=golden)
    if not golden.is_file():
        res.status = MISSING
    else:
        ref = load_png(golden)
        res.share = differing_share(pixels, ref, settings.threshold)
        if ref.shape != pixels.shape:
            res.note = f"size {ref.shape[1]}x{ref.shape[0]} -> {pixels.shape[1]}x{pixels.shape[0]}"
        if res.share > settings.tolerance:
            res.status = FAIL
            settings.out.mkdir(parents=True, exist_ok=True)
            res.diff = settings.out / f"{id_}.diff.png"
            write_bytes_atomic(res.diff, encode_png(diff_image(pixels, ref, settings.threshold)))
    if res.status != PASS:
        settings.out.mkdir(parents=True, exist_ok=True)
        res.new = settings.out / f"{id_}.new.png"
        write_bytes_atomic(res.new, encode_png(pixels))
    return res


def check_numbers(name: str, numbers: dict, settings: Settings) -> tuple[list[str], bool, Path]:
    """(differences, golden missing, golden path) for a scene's numbers; OUT/<name>.new.json
    on a difference."""
    golden = settings.golden / f"{name}.json"
    if not golden.is_file():
        return [], True, golden
    diffs = compare_numbers(_read_json(golden), numbers, settings.rtol)
    if diffs:
        settings.out.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(settings.out / f"{name}.new.json", _json_bytes(numbers))
    return diffs, False, golden


def check_scene(path, settings: Settings, ctx, scene: Scene | None = None) -> SceneResult:
    scene = scene or load_scene(path)
    name = Path(path).stem
    families, renders = render_variants(scene, ctx, settings.backend)
    res = SceneResult(name, str(path), PASS)
    for v, pixels in renders:
        res.variants.append(check_image(name + v.suffix, pixels, settings, v))
    res.numbers, res.numbers_missing, res.numbers_golden = check_numbers(
        name, scene_numbers(name, families, settings.backend), settings)
    if res.numbers_missing or any(v.status == MISSING for v in res.variants):
        res.status = MISSING
    elif res.numbers or any(v.status == FAIL for v in res.variants):
        res.status = FAIL
    res.message = describe(res, settings)
    return res


def update_scene(path, settings: Settings, ctx, scene: Scene | None = None) -> SceneResult:
    """Write the scene's goldens (PNG per variant and the JSON), atomically; files whose bytes
    would not change are left alone."""
    scene = scene or load_scene(path)
    name = Path(path).stem
    settings.golden.mkdir(parents=True, exist_ok=True)
    families, renders = render_variants(scene, ctx, settings.backend)
    files = [(settings.golden / f"{name}{v.suffix}.png", encode_png(px), v) for v, px in renders]
    files.append((settings.golden / f"{name}.json", _json_bytes(scene_numbers(name, families, settings.backend)), None))
    res = SceneResult(name, str(path), UNCHANGED)
    written = []
    for target, data, v in files:
        same = target.is_file() and target.read_bytes() == data
        if not same:
            write_bytes_atomic(target, data)
            written.append(target.name)
        if v is not None:
            res.variants.append(VariantResult(name + v.suffix, v, UNCHANGED if same else UPDATED, golden=target))
    if written:
        res.status = UPDATED
        res.message = f"updated {name}: wrote {', '.join(written)}"
    else:
        res.message = f"unchanged {name}: goldens already match"
    return res


def describe(res: SceneResult, settings: Settings) -> str:
    """The scene's one line."""
    if res.status == PASS:
        shares = " / ".join(f"{v.share:.2%}" for v in res.variants)
        n = len(res.variants)
        return f"ok      {res.name} ({n} render{'s' if n != 1 else ''}, {shares} of pixels differ; numbers agree)"
    parts = []
    missing = [str(v.golden) for v in res.variants if v.status == MISSING]
    if res.numbers_missing:
        missing.append(str(res.numbers_golden))
    if missing:
        parts.append("no golden " + ", ".join(missing) + f" ({settings.update_hint} writes it)")
    for v in res.variants:
        if v.status == FAIL:
            size = f", {v.note}" if v.note else ""
            which = f"variant {v.variant.name}: " if v.variant.name else ""
            parts.append(f"{which}{v.share:.2%} of pixels differ (tolerance {settings.tolerance:.2%}{size}), "
                         f"diff {v.diff}")
    if res.numbers:
        parts.append("numbers: " + summarise(res.numbers))
    tag = "MISSING" if res.status == MISSING else "FAIL   "
    return f"{tag} {res.name}: " + "; ".join(parts)
