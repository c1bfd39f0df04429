"""Bad input raises, with the command line's message for the same mistake.

Where the command line has the same check, the Python message is its message
with the flag replaced by the argument's name (``-k: K = 0 …`` → ``k: K = 0 …``),
a file named as the command line names it, or an array named by its argument
where the command line names the file (``nan.exr: texel (3, 5) …`` →
``tangents: texel (3, 5) …``). clap's own prefix for values it parses itself
(``invalid value 'x' for '--clusters <CLUSTERS>': …``) becomes the argument's
name. ``ValueError`` for bad arguments and bad file contents, ``OSError``
subclasses for files that cannot be read or written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import fiberlod
from conftest import Cli, clap_tail


def raises(exc: type[BaseException], fn, *args, **kwargs) -> str:
    """Calls ``fn``, which must raise ``exc``; returns its message."""
    with pytest.raises(exc) as info:
        fn(*args, **kwargs)
    return str(info.value)


def flag_to_arg(cli_message: str, flag: str, arg: str) -> str:
    """The CLI's message with its leading flag as the Python argument."""
    assert cli_message.startswith(flag), cli_message
    return arg + cli_message[len(flag) :]


# --- same mistake, same message ---------------------------------------------------------------


@pytest.mark.parametrize(
    "cli_args, flag, arg, call",
    [
        (["pattern", "knit", "--resolution", 100], "--resolution", "resolution", lambda: fiberlod.pattern("knit", 100)),
        (["pattern", "knit", "--twist", 95], "--twist", "twist", lambda: fiberlod.pattern("knit", twist=95)),
        (["pattern", "plain", "--dip", 90], "--dip", "dip", lambda: fiberlod.pattern("plain", dip=90)),
        (["pattern", "satin", "--repeats", 3], "--repeats", "repeats", lambda: fiberlod.pattern("satin", repeats=3)),
        (["pattern", "knit", "--yarn-width", 1.5], "--yarn-width", "yarn_width", lambda: fiberlod.pattern("knit", yarn_width=1.5)),
        (["bake", "builtin:knit", "-k", 0], "-k", "k", lambda: fiberlod.bake("builtin:knit", k=0)),
        (["bake", "builtin:knit", "-k", 65], "-k", "k", lambda: fiberlod.bake("builtin:knit", k=65)),
        (["render-ortho", "builtin:knit", "-k", 65], "-k", "k", lambda: fiberlod.render_ortho("builtin:knit", "vmf", k=65)),
        (["render-ortho", "builtin:knit", "--method", "vmf:foo"], "--method", "method", lambda: fiberlod.render_ortho("builtin:knit", "vmf:foo")),
        (["render-ortho", "builtin:knit", "--config", "Z9"], "--config", "config", lambda: fiberlod.reference_ortho("builtin:knit", "Z9")),
        (["render-ortho", "builtin:knit", "--lod", 9], "--lod", "lod", lambda: fiberlod.reference_ortho("builtin:knit", lod=9)),
        (["render-ortho", "builtin:knit", "--lod", -1], "--lod", "lod", lambda: fiberlod.render_ortho("builtin:knit", "vmf", lod=-1)),
        (["render-ortho", "builtin:knit", "--offset", "2e6,0"], "--offset", "offset", lambda: fiberlod.reference_ortho("builtin:knit", offset=(2e6, 0))),
    ],
    ids=["resolution", "twist", "dip", "repeats", "yarn_width", "k=0", "k=65", "render k", "method", "config", "lod 9", "lod -1", "offset"],
)
def test_flag_errors_match_cli(cli: Cli, tmp_path: Path, cli_args: list, flag: str, arg: str, call) -> None:
    """A bad option: the Python message is the CLI's with the flag as the argument's name."""
    if cli_args[0] == "pattern":
        cli_args = [*cli_args, "-o", "x.png"]
    elif cli_args[0] == "bake":
        cli_args = [*cli_args, "-o", "x.flbake"]
    else:
        cli_args = [*cli_args, "-o", "x.exr"]
    expected = flag_to_arg(cli.error(*cli_args, cwd=tmp_path), flag, arg)
    assert raises(ValueError, call) == expected


@pytest.mark.parametrize(
    "cli_args, arg, call",
    [
        (["pattern", "tweed", "-o", "x.png"], None, lambda: fiberlod.pattern("tweed")),
        (["bake", "builtin:knit", "--clusters", "kmeans", "-o", "x.flbake"], "clusters", lambda: fiberlod.bake("builtin:knit", clusters="kmeans")),
        (["render-ortho", "builtin:knit", "--material", "wool", "-o", "x.exr"], "material", lambda: fiberlod.reference_ortho("builtin:knit", material="wool")),
        (["render-ortho", "builtin:knit", "--material", "wool", "-o", "x.exr"], "preset", lambda: fiberlod.Material("wool")),
        (["render-ortho", "builtin:knit", "--size", 0, "-o", "x.exr"], "size", lambda: fiberlod.render_ortho("builtin:knit", "vmf", size=0)),
        (["render-ortho", "builtin:knit", "--size", "20000", "-o", "x.exr"], "size", lambda: fiberlod.reference_ortho("builtin:knit", size=(8, 20000))),
        (["render-ortho", "--wi", "200,0", "--wo", "0,0", "builtin:knit", "-o", "x.exr"], "theta", lambda: fiberlod.direction(200, 0)),
    ],
    ids=["pattern", "clusters", "material", "preset", "size 0", "size 20000", "theta"],
)
def test_parsed_value_errors_match_cli(cli: Cli, tmp_path: Path, cli_args: list, arg: str | None, call) -> None:
    """A value the CLI's parser refuses: the Python message is the parser's, prefixed by the argument."""
    tail = clap_tail(cli.error(*cli_args, cwd=tmp_path))
    assert raises(ValueError, call) == (tail if arg is None else f"{arg}: {tail}")


def test_unknown_method_and_preset_names(cli: Cli, tmp_path: Path) -> None:
    """Unknown names list the valid ones, in the CLI's words."""
    expected = flag_to_arg(cli.error("render-ortho", "builtin:knit", "--method", "vmff", "-o", "x.exr", cwd=tmp_path), "--method", "method")
    b = fiberlod.bake(fiberlod.pattern("knit", 32), k=2)
    uv = np.zeros((1, 2))
    assert raises(ValueError, b.filter, "vmff", uv, 0, [0, 0, 1], [0, 0, 1]) == expected
    assert raises(ValueError, fiberlod.render_ortho, b, "vmff") == expected
    for m in fiberlod.METHODS:
        assert m in expected
    msg = raises(ValueError, b.filter, "vmf", uv, 0, [0, 0, 1], [0, 0, 1], material=3)
    assert msg.startswith("material: ")


def test_missing_files_match_cli(cli: Cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A missing file is a ``FileNotFoundError`` naming it, with the CLI's message and ``errno`` set."""
    monkeypatch.chdir(tmp_path)
    expected = cli.error("bake", "nope.png", "-o", "x.flbake", cwd=tmp_path)
    assert expected == "nope.png: No such file or directory (os error 2)"
    with pytest.raises(FileNotFoundError) as info:
        fiberlod.bake(str(tmp_path / "nope.png"))
    assert str(info.value) == expected.replace("nope.png", str(tmp_path / "nope.png"))
    assert info.value.errno == 2
    assert isinstance(info.value, OSError)
    assert raises(FileNotFoundError, fiberlod.load_map, Path("nope.png")) == expected

    inspect = cli.error("inspect", "nope.flbake", cwd=tmp_path)
    msg = raises(FileNotFoundError, fiberlod.load_bake, "nope.flbake")
    assert msg == "nope.flbake: No such file or directory (os error 2)"
    assert inspect == msg

    diff = cli.error("diff", "nope.exr", "r.exr", cwd=tmp_path)
    msg = raises(FileNotFoundError, fiberlod.load_image, "nope.exr")
    assert diff == msg


def test_nan_tangents_match_cli(cli: Cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A NaN tangent is refused at its texel, (column, row): the file by its name, an array as ``tangents``."""
    monkeypatch.chdir(tmp_path)
    t = fiberlod.pattern("knit", 32)
    t[5, 3, 1] = np.nan
    fiberlod.save_image(tmp_path / "nan.exr", t)  # an RGB EXR: tangents with coverage 1
    expected = cli.error("bake", "nan.exr", "-o", "x.flbake", cwd=tmp_path)
    assert expected == "nan.exr: texel (3, 5): tangent is NaN"
    assert raises(ValueError, fiberlod.bake, "nan.exr") == expected
    assert raises(ValueError, fiberlod.load_map, tmp_path / "nan.exr") == expected.replace("nan.exr", str(tmp_path / "nan.exr"))
    assert raises(ValueError, fiberlod.bake, t) == "tangents: texel (3, 5): tangent is NaN"
    assert raises(ValueError, fiberlod.texel_response, t, [0, 0, 1], [0, 0, 1]) == "tangents: texel (3, 5): tangent is NaN"
    assert raises(ValueError, fiberlod.reference_ortho, t, lod=0, size=4) == "tangents: texel (3, 5): tangent is NaN"
    assert raises(ValueError, fiberlod.save_map, tmp_path / "m.exr", t) == "tangents: texel (3, 5): tangent is NaN"
    assert not (tmp_path / "m.exr").exists()
    # Coverage out of range, and a tangent far from unit length.
    c = fiberlod.pattern("knit", 32, coverage=True)
    c[2, 7, 3] = 1.5
    assert raises(ValueError, fiberlod.bake, c) == "tangents: texel (7, 2): coverage 1.5 is outside [0, 1]"
    c = fiberlod.pattern("knit", 32, coverage=True)
    c[0, 1, :3] *= 0.5
    assert raises(ValueError, fiberlod.bake, c).startswith("tangents: texel (1, 0): tangent length 0.5 is not unit")


def test_not_a_power_of_two_matches_cli(cli: Cli, tmp_path: Path) -> None:
    """A map that is not a square power of two: the CLI's message, naming the file or ``tangents``."""
    t = fiberlod.pattern("knit", 32, coverage=True)[:, :12]
    fiberlod.save_map(tmp_path / "m.exr", t)
    expected = cli.error("bake", "m.exr", "-o", "x.flbake", cwd=tmp_path)
    assert expected == "m.exr: 12×32 is not a square power of two; the MIP pyramid needs one"
    assert raises(ValueError, fiberlod.bake, t) == expected.replace("m.exr", "tangents")
    assert raises(ValueError, fiberlod.reference_ortho, t) == expected.replace("m.exr", "tangents")
    assert raises(ValueError, fiberlod.render_ortho, t, "vmf") == expected.replace("m.exr", "bake")
    # Any size loads, and the response needs no pyramid.
    assert fiberlod.texel_response(t, [0, 0, 1], [0, 0, 1]).shape == (32, 12, 3)


def test_bad_files_match_cli(cli: Cli, tmp_path: Path) -> None:
    """A file that is not what its name says: ``ValueError`` with the CLI's message."""
    (tmp_path / "junk.flbake").write_bytes(b"not a bake at all")
    expected = cli.error("inspect", "junk.flbake", cwd=tmp_path)
    assert expected.startswith("junk.flbake: ")
    msg = raises(ValueError, fiberlod.load_bake, tmp_path / "junk.flbake")
    assert msg == expected.replace("junk.flbake", str(tmp_path / "junk.flbake"))
    (tmp_path / "map.txt").write_text("x")
    expected = cli.error("bake", "map.txt", "-o", "x.flbake", cwd=tmp_path)
    assert expected == "map.txt: unknown tangent map extension '.txt' (expected .png or .exr)"
    assert raises(ValueError, fiberlod.load_map, "map.txt") == expected
    assert raises(ValueError, fiberlod.save_map, "map.txt", fiberlod.pattern("knit", 32)) == expected
    assert raises(ValueError, fiberlod.bake, "builtin:tweed").startswith("builtin:tweed: pattern: unknown pattern 'tweed'")
    assert cli.error("bake", "builtin:tweed", "-o", "x.flbake", cwd=tmp_path) == raises(ValueError, fiberlod.load_map, "builtin:tweed")
    # A bake is saved under a .flbake name only, as `fiberlod bake -o` takes it.
    b = fiberlod.bake("builtin:knit", k=2)
    assert raises(ValueError, b.save, tmp_path / "b.png") == f"{tmp_path / 'b.png'}: a bake is written as .flbake; name it *.flbake"
    assert not (tmp_path / "b.png").exists()
    assert "name it *.flbake" in cli.error("bake", "builtin:knit", "-k", "2", "-o", "b.png", cwd=tmp_path)


def test_diff_errors_match_cli(cli: Cli, tmp_path: Path) -> None:
    """``rel_mse``/``flip`` refuse what ``fiberlod diff`` refuses: non-finite pixels, two sizes, ``ppd`` out of range."""
    ref = fiberlod.reference_ortho("builtin:knit", "B1", 3, (6, 4))
    bad = ref.copy()
    bad[2, 5, 0] = np.inf
    fiberlod.save_image(tmp_path / "r.exr", ref)
    fiberlod.save_image(tmp_path / "bad.exr", bad)
    fiberlod.save_image(tmp_path / "small.exr", ref[:3])
    expected = cli.error("diff", "bad.exr", "r.exr", cwd=tmp_path)
    assert expected == "bad.exr: pixel (5, 2) is infinite, not a finite radiance"
    assert raises(ValueError, fiberlod.rel_mse, bad, ref) == expected.replace("bad.exr", "test")
    assert raises(ValueError, fiberlod.flip, ref, bad) == expected.replace("bad.exr", "reference")
    expected = cli.error("diff", "small.exr", "r.exr", cwd=tmp_path)
    assert expected == "small.exr is 6×3 but the reference r.exr is 6×4"
    assert raises(ValueError, fiberlod.mse, ref[:3], ref) == expected.replace("small.exr", "test").replace(" r.exr", "")
    expected = flag_to_arg(cli.error("diff", "r.exr", "r.exr", "--ppd", 0, cwd=tmp_path), "--ppd", "ppd")
    assert raises(ValueError, fiberlod.flip, ref, ref, ppd=0) == expected
    assert raises(ValueError, fiberlod.flip, ref, ref, exposure=-1.0) == "exposure: must be finite and positive, got -1"


# --- checks the command line has no twin of ------------------------------------------------------


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: fiberlod.bake(np.zeros((8, 8, 2))), "tangents: expected tangents of shape (H, W, 3), or (H, W, 4) with coverage in the fourth channel, got shape (8, 8, 2)"),
        (lambda: fiberlod.bake(np.zeros(3)), "tangents: expected tangents of shape (H, W, 3), or (H, W, 4) with coverage in the fourth channel, got shape (3,)"),
        (lambda: fiberlod.bake([["a"]]), "tangents: cannot be read as a float32 array"),
        (lambda: fiberlod.save_map("m.exr", np.zeros((0, 4, 3))), "tangents: a tangent map must be at least 1×1, got 4×0"),
        (lambda: fiberlod.rel_mse(np.zeros((4, 4)), np.zeros((4, 4))), "test: expected an image of shape (H, W, 3), got shape (4, 4)"),
        (lambda: fiberlod.flip(np.zeros((4, 4, 3)), np.zeros((4, 4, 4))), "reference: expected an image of shape (H, W, 3), got shape (4, 4, 4)"),
        (lambda: fiberlod.texel_response("builtin:knit", [0, 0, 2], [0, 0, 1]), "wi: (0, 0, 2) has length 2, not 1"),
        (lambda: fiberlod.texel_response("builtin:knit", [0, 0, 1], [0, np.nan, 1]), "wo: (0, NaN, 1) is not finite"),
        (lambda: fiberlod.texel_response("builtin:knit", [[0, 0, 1]], [0, 0, 1]), "wi: expected one direction of shape (3,), got shape (1, 3)"),
        (lambda: fiberlod.reference_ortho("builtin:knit", ([0, 0, 1],)), "config: expected a pair of unit directions (wi, wo), got 1 items"),
        (lambda: fiberlod.reference_ortho("builtin:knit", ([0, 0, 1], [1, 0])), "wo: expected a direction of shape (3,) or (N, 3), got shape (2,)"),
        (lambda: fiberlod.bake("builtin:knit", seed=-1), "seed: -1 is not an integer in 0..=18446744073709551615"),
        (lambda: fiberlod.pattern("knit", resolution=-8), "resolution: -8 is not an integer in 0..=4294967295"),
        (lambda: fiberlod.bake_options("vmf:near"), "method: unknown method 'vmf:near' (expected one of naive, toksvig, moments, vmf-paper, vmf)"),
        (lambda: fiberlod.save_image("x.jpg", np.zeros((2, 2, 3))), "x.jpg: unknown image extension '.jpg' (expected .exr or .png)"),
        (lambda: fiberlod.Material(beta_r=0.1), "beta_r = 0.1 must be within 0.5..=90 degrees"),
        (lambda: fiberlod.Material("silk", alpha_tt=45), "alpha_tt = 45 must be within -30..=30 degrees"),
        (lambda: fiberlod.Material(a_d=[0.1, -0.1, 0.1]), "a_d = [0.1, -0.1, 0.1] must be finite and non-negative"),
        (lambda: fiberlod.Material(a_r=[0.1, 0.2]), "a_r: expected one grey value or three RGB values, got 2"),
    ],
)
def test_argument_errors_name_the_argument(call, message: str) -> None:
    """Shapes, directions, seeds and material ranges: a ``ValueError`` naming the argument."""
    assert raises(ValueError, call).startswith(message)


def test_filter_argument_errors() -> None:
    """``Bake.filter`` checks every array: shapes agree, values finite, LoD in the pyramid (the library's message)."""
    b = fiberlod.bake(fiberlod.pattern("knit", 32, coverage=True), k=2)
    uv = np.array([[0.1, 0.2], [0.3, 0.4]], np.float32)
    z = [0.0, 0.0, 1.0]
    assert raises(ValueError, b.filter, "vmf", uv, 6, z, z) == "lod: LoD 6 is outside this pyramid's range 0..=5"
    assert raises(ValueError, b.filter, "vmf", uv, [0, np.nan], z, z) == "lod: LoD NaN is outside this pyramid's range 0..=5"
    assert raises(ValueError, b.filter, "vmf", uv, [0, 1, 2], z, z) == "lod: shape (3,) does not match uv's (2,) (give one LoD, or one per row)"
    assert raises(ValueError, b.filter, "vmf", uv[:, :1], 0, z, z) == "uv: expected shape (N, 2), got shape (2, 1)"
    bad = uv.copy()
    bad[1, 0] = np.nan
    assert raises(ValueError, b.filter, "vmf", bad, 0, z, z) == "uv: row 1: (NaN, 0.4) is not finite"
    assert raises(ValueError, b.filter, "vmf", uv, 0, [z, z, z], z).startswith("wi: shape (3, 3) does not match uv's (2,)")
    assert raises(ValueError, b.filter, "vmf", uv, 0, z, [z, [0, 0, 0.5]]).startswith("wo: row 1: (0, 0, 0.5) has length 0.5, not 1")


def test_output_folder_must_exist(tmp_path: Path) -> None:
    """Writing into a missing folder is a ``FileNotFoundError`` naming the file; nothing is left behind."""
    b = fiberlod.bake(fiberlod.pattern("knit", 32), k=1)
    target = tmp_path / "no" / "b.flbake"
    msg = raises(FileNotFoundError, b.save, target)
    assert msg.startswith(f"{target}: No such file or directory")
    msg = raises(FileNotFoundError, fiberlod.save_image, tmp_path / "no" / "x.exr", np.zeros((2, 2, 3)))
    assert msg.startswith(f"{tmp_path / 'no' / 'x.exr'}: ")
    folder = tmp_path / "folder.exr"
    folder.mkdir()
    assert raises(IsADirectoryError, fiberlod.save_map, folder, fiberlod.pattern("knit", 32)).startswith(f"{folder}: ")
    assert not (tmp_path / "no").exists()
