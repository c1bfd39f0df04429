"""Type stubs of fiberlod's extension module (re-exported by ``fiberlod``)."""

import os
from typing import Any, Literal, Mapping, Sequence, Tuple, Union, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

METHODS: Tuple[str, ...]
"""The filter methods: naive, toksvig, moments, vmf-paper, vmf."""
FILTERS: Tuple[str, ...]
"""Every filter name without vmf's variants: the METHODS and the baseline separate (mean colour times vmf)."""
PRESETS: Tuple[str, ...]
"""The material presets: demo, silk, cotton, polyester, fleece, gabardine."""
PATTERNS: Tuple[str, ...]
"""The procedural patterns: knit, plain, twill, satin."""
FABRICS: Tuple[str, ...]
"""The built-in coloured fabrics, named "builtin:<fabric>" wherever a map is: shot-silk, tartan."""
CONFIGS: Mapping[str, Tuple[Tuple[float, float], Tuple[float, float]]]
"""The standard light/view configurations: id -> ((θi, φi), (θo, φo)) in degrees."""
K_MAX: int
"""The largest cluster count a bake takes (64)."""
DEFAULT_PPD: float
"""ꟻLIP's default pixels per degree (67)."""

PathLike = Union[str, "os.PathLike[str]"]
MapLike = Union[ArrayLike, PathLike, "Bake"]
"""A tangent map: (H, W, 3) or (H, W, 4) array, .png/.exr/.wif path, "builtin:<pattern>", "builtin:<fabric>", or a Bake (its level 0)."""
MaterialLike = Union["Material", str]
"""A Material, or a preset name."""
Config = Union[str, Tuple[ArrayLike, ArrayLike]]
"""A configuration id such as "B1", or a pair of unit directions (wi, wo)."""
Size = Union[int, Tuple[int, int]]
"""N, or (W, H)."""

class Material:
    """The BCSDF's material: R, TT and D lobes.

    Starts from a preset (``PRESETS``) and replaces the parameters given: the
    widths ``beta_r``, ``beta_tt``, ``gamma_tt`` in degrees (0.5..=90), the
    tilts ``alpha_r``, ``alpha_tt`` in degrees (-30..=30), the albedos
    ``a_r``, ``a_tt``, ``a_d`` as one grey value or three RGB values.
    """

    def __init__(
        self,
        preset: str = "demo",
        *,
        beta_r: float | None = None,
        alpha_r: float | None = None,
        beta_tt: float | None = None,
        alpha_tt: float | None = None,
        gamma_tt: float | None = None,
        a_r: float | Sequence[float] | None = None,
        a_tt: float | Sequence[float] | None = None,
        a_d: float | Sequence[float] | None = None,
    ) -> None: ...
    @staticmethod
    def presets() -> list[str]:
        """The preset names, in order."""
    @property
    def preset(self) -> str:
        """The preset this material started from."""
    @property
    def beta_r(self) -> float:
        """β_R, the R lobe's longitudinal width, degrees."""
    @property
    def alpha_r(self) -> float:
        """α_R, the R lobe's longitudinal shift, degrees."""
    @property
    def beta_tt(self) -> float:
        """β_TT, the TT lobe's longitudinal width, degrees."""
    @property
    def alpha_tt(self) -> float:
        """α_TT, the TT lobe's longitudinal shift, degrees."""
    @property
    def gamma_tt(self) -> float:
        """γ_TT, the TT lobe's azimuthal width, degrees."""
    @property
    def a_r(self) -> Tuple[float, float, float]:
        """A_R, the R lobe's RGB albedo."""
    @property
    def a_tt(self) -> Tuple[float, float, float]:
        """A_TT, the TT lobe's RGB albedo."""
    @property
    def a_d(self) -> Tuple[float, float, float]:
        """A_D, the D lobe's RGB albedo."""
    def params(self) -> dict[str, Any]:
        """The parameters as the library holds them: radians, RGB tuples."""
    def describe(self) -> str:
        """One line in degrees, as reports print a material."""
    def __eq__(self, other: object) -> bool: ...
    def __hash__(self) -> int: ...

class Bake:
    """A baked tangent map: K cluster directions, level 0's texels, linear MIP pyramids.

    Made by ``bake(...)`` or ``load_bake(path)``.
    """

    @property
    def size(self) -> int:
        """Level 0's side in texels."""
    @property
    def levels(self) -> int:
        """How many MIP levels (the last is 1×1)."""
    @property
    def max_lod(self) -> float:
        """The coarsest LoD, ``levels - 1``."""
    @property
    def k(self) -> int:
        """Clusters per texel K."""
    @property
    def clusters(self) -> Literal["adaptive", "fixed"]:
        """How the cluster directions were chosen."""
    @property
    def covariance(self) -> bool:
        """Whether each cluster's second moment is stored."""
    @property
    def seed(self) -> int:
        """The k-means seed it was baked with."""
    @property
    def has_colour(self) -> bool:
        """Whether the bake carries yarn colour (every filter then colours TT and D)."""
    def colour(self) -> NDArray[np.float32] | None:
        """Level 0's linear RGB yarn colour, (H, W, 3), or None for an uncoloured bake."""
    @property
    def directions(self) -> NDArray[np.float32]:
        """The K unit cluster directions, (K, 3)."""
    def options(self) -> dict[str, Any]:
        """The options it was baked with, as ``bake``'s keyword arguments."""
    def tangents(self, *, coverage: bool = False) -> NDArray[np.float32]:
        """The map it was baked from: (H, W, 3), or (H, W, 4) with coverage."""
    def suits(self, method: str) -> bool:
        """Whether this is the bake ``method`` is defined on (``bake_options(method)``)."""
    def info(self) -> dict[str, Any]:
        """What ``fiberlod inspect`` prints, as numbers (size, levels, k, clusters, seed, covariance, ...)."""
    def save(self, path: PathLike) -> None:
        """Writes the .flbake file, whole or not at all."""
    def filter(
        self,
        method: str,
        uv: ArrayLike,
        lod: ArrayLike,
        wi: ArrayLike,
        wo: ArrayLike,
        material: MaterialLike = "demo",
    ) -> NDArray[np.float32]:
        """The filtered response (any FILTERS name or a vmf variant) at uv (..., 2) and lod (scalar or (...)) for wi, wo ((3,) or (..., 3)); returns (..., 3)."""

def pattern(
    name: str,
    resolution: int = 256,
    seed: int = 1,
    *,
    repeats: int | None = None,
    yarn_width: float | None = None,
    twist: float | None = None,
    dip: float | None = None,
    coverage: bool = False,
) -> NDArray[np.float32]:
    """A procedural tangent map (``fiberlod pattern``): (H, W, 3), or (H, W, 4) with coverage."""

def load_map(path: PathLike, *, coverage: bool = False) -> NDArray[np.float32]:
    """Loads a .png/.exr/.wif tangent map, "builtin:<pattern>" or "builtin:<fabric>": (H, W, 3), or (H, W, 4) with coverage."""

def load_colour(path: PathLike) -> NDArray[np.float32] | None:
    """The linear RGB yarn colour a map source brings (its <stem>.colour.png/.exr, a .wif's or a fabric's yarns), (H, W, 3), or None."""

def save_map(path: PathLike, tangents: ArrayLike, *, preview: PathLike | None = None) -> None:
    """Saves a tangent map: .png 16-bit RGBA or .exr float RGBA; optionally the preview PNG."""

def texel_response(
    tangents: MapLike,
    wi: ArrayLike,
    wo: ArrayLike,
    material: MaterialLike = "demo",
    *,
    colour: ArrayLike | None = None,
) -> NDArray[np.float32]:
    """The exact per-texel response c·(S_R + rgb·(S_TT + S_D))·cos θi, (H, W, 3); rgb = 1 for an uncoloured map."""

def direction(theta: float, phi: float) -> NDArray[np.float32]:
    """The unit direction at θ degrees from the normal and azimuth φ degrees, (3,)."""

def bake(
    tangents: MapLike,
    k: int = 16,
    clusters: Literal["adaptive", "fixed"] = "adaptive",
    seed: int = 1,
    *,
    covariance: bool = True,
    colour: ArrayLike | None = None,
) -> Bake:
    """Bakes a square power-of-two tangent map (``fiberlod bake``); colour (H, W, 3) linear RGB replaces the source's."""

def bake_options(method: str, k: int = 16, seed: int = 1) -> dict[str, Any]:
    """The bake ``method`` is defined on, as ``bake``'s keyword arguments."""

def load_bake(path: PathLike) -> Bake:
    """Reads and validates a .flbake file."""

def render_ortho(
    bake: Union[Bake, MapLike],
    method: str,
    config: Config = "B1",
    lod: float = 3.0,
    size: Size = 256,
    *,
    offset: Tuple[float, float] = (0.0, 0.0),
    material: MaterialLike = "demo",
    k: int = 16,
    colour: ArrayLike | None = None,
) -> NDArray[np.float32]:
    """The plane-ortho scene with one method (``fiberlod render-ortho``), (H, W, 3) linear; colour only with a map, not a Bake."""

def reference_ortho(
    tangents: MapLike,
    config: Config = "B1",
    lod: float = 3.0,
    size: Size = 256,
    *,
    offset: Tuple[float, float] = (0.0, 0.0),
    material: MaterialLike = "demo",
    colour: ArrayLike | None = None,
) -> NDArray[np.float32]:
    """The exact plane-ortho reference, (H, W, 3) linear, with the map's yarn colour in TT and D."""

def rel_mse(test: ArrayLike, reference: ArrayLike) -> float:
    """MSE / mean(reference²) on linear radiance (``fiberlod diff``'s relative MSE)."""

def mse(test: ArrayLike, reference: ArrayLike) -> float:
    """Mean squared error on linear radiance (``fiberlod diff``'s MSE)."""

@overload
def flip(
    test: ArrayLike,
    reference: ArrayLike,
    exposure: float | None = None,
    ppd: float = 67.0,
    *,
    return_map: Literal[False] = False,
) -> float:
    """Mean ꟻLIP (LDR) of test against reference at one exposure (default from the reference);
    with return_map=True, (mean, (H, W) error map)."""
@overload
def flip(
    test: ArrayLike,
    reference: ArrayLike,
    exposure: float | None = None,
    ppd: float = 67.0,
    *,
    return_map: Literal[True],
) -> Tuple[float, NDArray[np.float32]]: ...
def exposure_for(reference: ArrayLike) -> float:
    """The exposure mapping the reference's 99th-percentile luminance to 0.7."""

def to_srgb8(image: ArrayLike, exposure: float | None = None) -> NDArray[np.uint8]:
    """The image tonemapped to 8-bit sRGB, (H, W, 3)."""

def save_image(path: PathLike, image: ArrayLike, exposure: float | None = None) -> None:
    """Writes .exr (linear float RGB) or .png (8-bit sRGB at the exposure)."""

def load_image(path: PathLike) -> NDArray[np.float32]:
    """Reads a linear EXR's RGB, (H, W, 3)."""
