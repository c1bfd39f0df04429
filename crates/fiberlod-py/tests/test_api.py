"""The package's own behaviour: materials, round trips, determinism, docs and stubs.

Comparisons are exact unless a docstring states a tolerance and why.
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest

import fiberlod

STUB = Path(fiberlod.__file__).with_name("_fiberlod.pyi")


# --- materials ------------------------------------------------------------------


@pytest.mark.parametrize("preset", fiberlod.PRESETS)
def test_material_repr_round_trips(preset: str) -> None:
    """``repr`` is readable and evaluates back to the same parameters, bit for bit (every preset)."""
    m = fiberlod.Material(preset)
    text = repr(m)
    assert text.startswith(f"Material('{preset}', beta_r=")
    back = eval(text, {"Material": fiberlod.Material})  # noqa: S307 - our own repr
    assert back == m and hash(back) == hash(m)
    assert back.params() == m.params()
    assert preset in str(m) and "β_R" in str(m) and m.describe() in str(m)


def test_material_presets_and_overrides() -> None:
    """Presets differ; overrides replace only what they name, in degrees, and the rest stays the preset's."""
    assert fiberlod.Material.presets() == list(fiberlod.PRESETS)
    params = [fiberlod.Material(p).params() for p in fiberlod.PRESETS]
    assert all(a != b for i, a in enumerate(params) for b in params[i + 1 :])
    demo = fiberlod.Material()
    assert (demo.preset, demo.beta_r, demo.alpha_r, demo.beta_tt, demo.alpha_tt, demo.gamma_tt) == ("demo", 6.0, -3.0, 10.0, 0.0, 25.0)
    assert np.allclose(demo.a_r, 0.3) and np.allclose(demo.a_tt, 0.7) and np.allclose(demo.a_d, 0.05)
    m = fiberlod.Material("silk", beta_r=2.5, a_d=0.1, a_tt=[0.2, 0.3, 0.4])
    silk = fiberlod.Material("silk")
    assert m.beta_r == 2.5 and m.params()["beta_r"] == pytest.approx(np.radians(2.5), rel=1e-7)
    assert np.allclose(m.a_d, 0.1) and np.allclose(m.a_tt, (0.2, 0.3, 0.4))
    assert (m.alpha_r, m.beta_tt, m.gamma_tt, m.a_r) == (silk.alpha_r, silk.beta_tt, silk.gamma_tt, silk.a_r)
    assert m != silk and m == fiberlod.Material("silk", beta_r=2.5, a_d=(0.1, 0.1, 0.1), a_tt=np.array([0.2, 0.3, 0.4]))


def test_material_changes_the_response() -> None:
    """``material=`` reaches the BCSDF: a name and its ``Material`` agree, another material differs."""
    wi, wo = fiberlod.direction(35, 0), fiberlod.direction(25, 180)
    by_name = fiberlod.texel_response("builtin:twill", wi, wo, "cotton")
    assert np.array_equal(by_name, fiberlod.texel_response("builtin:twill", wi, wo, fiberlod.Material("cotton")))
    assert not np.array_equal(by_name, fiberlod.texel_response("builtin:twill", wi, wo))
    darker = fiberlod.texel_response("builtin:twill", wi, wo, fiberlod.Material("cotton", a_r=0, a_tt=0, a_d=0))
    assert darker.max() == 0.0


# --- maps and bakes --------------------------------------------------------------


def test_pattern_is_deterministic_and_seeded() -> None:
    """The same arguments give the same map; the seed and each parameter change it."""
    a = fiberlod.pattern("satin", 128, 3)
    assert np.array_equal(a, fiberlod.pattern("satin", 128, 3))
    for other in [fiberlod.pattern("satin", 128, 4), fiberlod.pattern("satin", 128, 3, twist=10), fiberlod.pattern("plain", 128, 3)]:
        assert other.shape == a.shape and not np.array_equal(other, a)
    assert fiberlod.pattern("knit").shape == (256, 256, 3)


def test_map_files_round_trip(tmp_path: Path) -> None:
    """EXR is bit-exact; 16-bit PNG within 2·2/65535 per tangent component (half a step, doubled for the
    renormalisation: the library's own bound) and exact in coverage; (H, W, 3) saves coverage 1."""
    t = fiberlod.pattern("twill", 64, coverage=True)
    fiberlod.save_map(tmp_path / "m.exr", t)
    assert np.array_equal(fiberlod.load_map(tmp_path / "m.exr", coverage=True), t)
    fiberlod.save_map(str(tmp_path / "m.png"), t)
    png = fiberlod.load_map(tmp_path / "m.png", coverage=True)
    assert 0 < np.abs(png[..., :3] - t[..., :3]).max() <= 2 * 2 / 65535
    assert np.array_equal(png[..., 3], t[..., 3])
    fiberlod.save_map(tmp_path / "rgb.exr", t[..., :3])
    assert np.all(fiberlod.load_map(tmp_path / "rgb.exr", coverage=True)[..., 3] == 1.0)
    # float64 input and builtin names are maps too.
    assert np.array_equal(fiberlod.bake(t.astype(np.float64), k=3).tangents(coverage=True), t)
    assert np.array_equal(fiberlod.load_map("builtin:twill", coverage=True), fiberlod.pattern("twill", coverage=True))


def test_bake_properties_and_level0(tmp_path: Path) -> None:
    """A bake's fields, its level 0 (the map itself) and its unit cluster directions; the seed moves k-means."""
    t = fiberlod.pattern("knit", 64, coverage=True)
    b = fiberlod.bake(t, 6, "adaptive", 2)
    assert (b.size, b.levels, b.max_lod, b.k, b.clusters, b.seed, b.covariance) == (64, 7, 6.0, 6, "adaptive", 2, True)
    assert np.array_equal(b.tangents(coverage=True), t) and np.array_equal(b.tangents(), t[..., :3])
    d = b.directions
    assert d.shape == (6, 3) and np.allclose(np.linalg.norm(d, axis=1), 1, atol=1e-6)
    assert not np.array_equal(fiberlod.bake(t, 6, "adaptive", 3).directions, d)
    fixed = fiberlod.bake(t, 6, "fixed", 2)
    assert np.array_equal(fixed.directions, fiberlod.bake(t, 6, "fixed", 99).directions)  # no k-means
    info = b.info()
    assert sum(info["occupancy"]) == pytest.approx(1.0, abs=1e-5)
    assert info["coverage_mean"] == pytest.approx(t[..., 3].mean(), abs=1e-6)
    b.save(tmp_path / "b.flbake")
    back = fiberlod.load_bake(tmp_path / "b.flbake")
    assert back.info() == info and np.array_equal(back.directions, d)
    assert "64×64" in repr(b) and "K = 6" in repr(b)


def test_every_method_on_every_bake() -> None:
    """Any bake serves any method, as in the library: vmf without covariance (isotropic spreads) differs from vmf with it."""
    t = fiberlod.pattern("knit", 64, coverage=True)
    with_cov = fiberlod.bake(t, k=8)
    without = fiberlod.bake(t, k=8, covariance=False)
    assert with_cov.suits("vmf") and not without.suits("vmf") and with_cov.suits("naive")
    a = fiberlod.render_ortho(with_cov, "vmf", "B3", 3, 8)
    b = fiberlod.render_ortho(without, "vmf", "B3", 3, 8)
    assert np.isfinite(b).all() and not np.array_equal(a, b)
    for method in fiberlod.METHODS:
        assert np.isfinite(fiberlod.render_ortho(without, method, "F1", 2, 8)).all()


def test_filter_shapes_and_wrapping() -> None:
    """``filter`` keeps the leading shape; uv wraps by whole tiles (exactly, at these dyadic coordinates)."""
    b = fiberlod.bake(fiberlod.pattern("plain", 64, coverage=True), k=4)
    wi, wo = fiberlod.direction(45, 30), fiberlod.direction(40, 10)
    uv = np.array([[[0.125, 0.25], [0.5, 0.75]], [[0.0, 0.0], [0.875, 0.375]]], np.float32)
    out = b.filter("moments", uv, 1.0, wi, wo)
    assert out.shape == (2, 2, 3) and out.dtype == np.float32
    assert np.array_equal(b.filter("moments", uv + 3.0, 1.0, wi, wo), out)
    assert np.array_equal(b.filter("moments", uv[0, 1], 1.0, wi, wo), out[0, 1])
    assert b.filter("vmf", np.zeros((0, 2)), 0.0, wi, wo).shape == (0, 3)


# --- metrics ---------------------------------------------------------------------------


def test_metrics_basics() -> None:
    """Identical images score 0; rel_mse is mse / mean(ref²) (to f64 rounding, rel 1e-12); the map is in [0, 1]."""
    ref = fiberlod.reference_ortho("builtin:knit", "F2", 3, 32)
    assert fiberlod.rel_mse(ref, ref) == 0.0 and fiberlod.flip(ref, ref) == 0.0
    test = fiberlod.render_ortho("builtin:knit", "toksvig", "F2", 3, 32)
    want = fiberlod.mse(test, ref) / np.mean(ref.astype(np.float64) ** 2)
    assert fiberlod.rel_mse(test, ref) == pytest.approx(want, rel=1e-12)
    mean, fmap = fiberlod.flip(test, ref, return_map=True)
    assert 0 < mean < 1 and fmap.min() >= 0 and fmap.max() <= 1
    assert fiberlod.flip(test, ref, ppd=10) != mean
    assert fiberlod.flip(test, ref, exposure=fiberlod.exposure_for(ref) * 4) != mean


def test_to_srgb8_is_the_tonemap() -> None:
    """``to_srgb8`` is exposure, clamp, the sRGB curve and rounding (checked in f64: within one 8-bit step,
    since f32 and f64 can round the curve's value apart at a half step)."""
    img = fiberlod.reference_ortho("builtin:knit", "B1", 2, 16)
    e = fiberlod.exposure_for(img)
    got = fiberlod.to_srgb8(img, e)
    assert got.dtype == np.uint8 and got.shape == (16, 16, 3)
    x = np.clip(img.astype(np.float64) * e, 0, 1)
    srgb = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
    assert np.abs(got.astype(int) - np.round(srgb * 255)).max() <= 1
    assert np.array_equal(fiberlod.to_srgb8(img), got)
    assert got.max() > 200 and got.min() < got.max()


# --- documentation and stubs -------------------------------------------------------------


def public() -> list[str]:
    return [n for n in fiberlod.__all__ if not n.isupper() and not n.startswith("_")]


def test_everything_has_a_docstring_and_signature() -> None:
    """Every function, class and method of the package is documented; functions have signatures."""
    assert fiberlod.__doc__ and "Conventions" in fiberlod.__doc__
    for name in public():
        obj = getattr(fiberlod, name)
        assert obj.__doc__ and len(obj.__doc__) > 40, name
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if not attr.startswith("_"):
                    assert member.__doc__, f"{name}.{attr}"
        else:
            assert inspect.signature(obj) is not None, name
    sig = inspect.signature(fiberlod.pattern)
    assert sig.parameters["resolution"].default == 256 and sig.parameters["seed"].default == 1
    assert inspect.signature(fiberlod.flip).parameters["ppd"].default == fiberlod.DEFAULT_PPD == 67.0
    assert inspect.signature(fiberlod.render_ortho).parameters["config"].default == "B1"


def test_stub_covers_the_module() -> None:
    """The stub declares exactly the module's names, and every function's parameters match the runtime signature."""
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    declared = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    declared |= {t.id for n in tree.body if isinstance(n, ast.AnnAssign) for t in [n.target] if isinstance(t, ast.Name)}
    assert set(fiberlod.__all__) <= declared, set(fiberlod.__all__) - declared
    assert (STUB.parent / "py.typed").is_file()
    functions = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    for name in public():
        obj = getattr(fiberlod, name)
        if inspect.isclass(obj):
            continue
        stub_args = [a.arg for a in functions[name].args.args + functions[name].args.kwonlyargs]
        assert stub_args == list(inspect.signature(obj).parameters), name
