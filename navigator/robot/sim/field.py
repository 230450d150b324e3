"""Procedural arable field: parallel (optionally curved) crop rows with headlands at both ends
and a grass verge beyond the outermost rows. Every random choice comes from the seed.

World frame: x along the rows (row i runs from x=0 to x=row_length), y across them; row i's
centre line is y = i * row_spacing + offset_i + curve(x).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomllib
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

PRESET_DIR = Path(__file__).parent / "presets"


class Variation(BaseModel):
    model_config = ConfigDict(extra="forbid")
    enabled: bool = False
    strength: float = Field(0.5, ge=0.0, le=1.0)


class GapVariation(Variation):
    length: float = Field(0.6, gt=0, description="mean gap length, m")
    per_row: float = Field(1.0, ge=0, description="mean number of gaps per row")


class IlluminationConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: str = "sunny"  # sunny, cloudy, shadows
    strength: float = Field(0.5, ge=0.0, le=1.0)

    @field_validator("kind")
    @classmethod
    def _kind(cls, v: str) -> str:
        if v not in ("sunny", "cloudy", "shadows"):
            raise ValueError("illumination kind must be sunny, cloudy or shadows")
        return v


class FieldConfig(BaseModel):
    """A field; defaults are the paper's simulation table (sugar beet)."""

    model_config = ConfigDict(extra="forbid")
    name: str = "paper-sugar-beet"
    row_spacing: float = Field(0.60, gt=0.1, le=3.0)
    seed_spacing: float = Field(0.16, gt=0.02, le=2.0)
    plant_height: float = Field(0.06, ge=0.0, le=1.0)
    plant_height_var: float = Field(0.03, ge=0.0, le=1.0)
    plant_orientation_var_deg: float = Field(145.0, ge=0.0, le=180.0)
    row_length: float = Field(6.0, gt=0.5, le=500.0)
    rows: int = Field(20, ge=1, le=400)
    headland: float = Field(4.0, ge=0.5, description="bare soil beyond each end of the rows, m")
    verge: float = Field(0.5, ge=0.0, description="bare soil between the outermost row and the grass verge, m")
    growth: float = Field(0.4, ge=0.0, le=1.0, description="growth stage: 0 seedlings, 1 large canopy")
    weeds: Variation = Variation()
    gaps: GapVariation = GapVariation()
    curvature: Variation = Variation()
    tramlines: Variation = Variation()
    illumination: IlluminationConfig = IlluminationConfig()
    uneven_headland: Variation = Variation()
    irregular_spacing: Variation = Variation()
    unsown_rows: list[int] = Field(default_factory=list, description="rows (0-based) left unsown, e.g. for the sprayer's wheels")
    tramline_every: int | None = Field(None, ge=3, description="a tramline every N rows: rows N-1, 2N-1, ... unsown, with tyre tracks")
    tramline_unsown: int = Field(1, ge=1, le=2, description="rows left unsown side by side at each tramline")

    @model_validator(mode="after")
    def _unsown_inside(self) -> FieldConfig:
        bad = [i for i in self.unsown_rows if not 0 < i < self.rows - 1]
        if bad:
            raise ValueError(f"unsown_rows {bad}: only rows inside the field (1 to {self.rows - 2}) can be left unsown")
        return self

    def unsown(self) -> list[int]:
        """The rows left unsown (0-based, sorted): the given ones and the tramlines'; the
        outermost rows are always sown (an unsown outer row is a narrower field)."""
        rows = set(self.unsown_rows)
        if self.tramline_every:
            for first in range(self.tramline_every - 1, self.rows - 1, self.tramline_every):
                rows.update(i for i in range(first, first + self.tramline_unsown) if 0 < i < self.rows - 1)
        return sorted(rows)

    def sown(self) -> list[int]:
        """The rows sown (0-based, sorted): the ones a field run must cover."""
        skip = set(self.unsown())
        return [i for i in range(self.rows) if i not in skip]

    @property
    def width(self) -> float:
        return (self.rows - 1) * self.row_spacing


class FieldConfigError(ValueError):
    """A field config that cannot be read or is invalid."""


def preset_names() -> list[str]:
    return sorted(p.stem for p in PRESET_DIR.glob("*.toml"))


def load_field_config(name_or_path: str) -> FieldConfig:
    """A preset name (``paper-sugar-beet``, ``weedy``, ...) or a TOML file."""
    path = Path(name_or_path)
    if not path.suffix:
        path = PRESET_DIR / f"{name_or_path}.toml"
        if not path.exists():
            raise FieldConfigError(f"unknown field preset {name_or_path!r}; presets: {', '.join(preset_names())}")
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError as exc:
        raise FieldConfigError(f"{path}: no such field config") from exc
    except tomllib.TOMLDecodeError as exc:
        raise FieldConfigError(f"{path}: invalid TOML: {exc}") from exc
    try:
        return FieldConfig(**data)
    except ValidationError as exc:
        first = exc.errors()[0]
        loc = ".".join(str(p) for p in first["loc"])
        raise FieldConfigError(f"{path}: {loc}: {first['msg']}") from exc


@dataclass
class Field:
    """A generated field. Plants are on a (rows, slots) grid: slot j of row i sits near
    x = j * seed_spacing; ``present`` says whether a plant grows there."""

    config: FieldConfig
    seed: int
    row_offset: np.ndarray  # (rows,) lateral offsets of the rows, m
    plant_x: np.ndarray  # (rows, slots)
    plant_dy: np.ndarray  # (rows, slots) lateral offset from the row line, m
    plant_radius: np.ndarray  # (rows, slots) canopy radius, m
    plant_height: np.ndarray  # (rows, slots)
    plant_angle: np.ndarray  # (rows, slots) orientation, rad
    plant_leaves: np.ndarray  # (rows, slots) number of leaves
    present: np.ndarray  # (rows, slots) bool
    row_coverage: np.ndarray  # (rows, cells) bool at 1 cm: the labelled (skeleton) extent of each row
    curve_amp: float
    curve_wavelength: float
    curve_phase: float
    tramline_rows: np.ndarray  # row indices beside which tyre tracks run
    weed_density: float  # probability a 10 cm cell holds a weed
    sown: np.ndarray  # (rows,) bool: the row was sown (tramlines' rows are not)
    cell: float = 0.01
    weed_patches: list = dataclasses.field(default_factory=list)  # (x0, x1, density): dense weeds across the rows (a disturbance)
    sown_off: float = 0.0  # m: the farthest a stretch of a row is sown off its line (a disturbance), which the renderer must reach

    @property
    def rows(self) -> int:
        return self.config.rows

    def curve(self, x):
        if self.curve_amp == 0:
            return 0.0  # broadcasts
        x = np.asarray(x)
        k = 2 * np.pi / self.curve_wavelength
        if x.dtype == np.float32:
            return np.float32(self.curve_amp) * np.sin(x * np.float32(k) + np.float32(self.curve_phase))
        return self.curve_amp * np.sin(k * x + self.curve_phase)

    def row_y(self, i, x):
        """Centre line y of row i at x (broadcast over i and x)."""
        base = np.asarray(i) * self.config.row_spacing + self.row_offset[np.asarray(i)]
        return base + self.curve(x) + np.zeros_like(np.asarray(x, dtype=np.float64))

    def nearest_row(self, x, y):
        """Index of the row nearest to (x, y) (clipped to the field)."""
        u = np.asarray(y) - self.curve(x)
        return np.clip(np.rint(u / self.config.row_spacing), 0, self.rows - 1).astype(np.int64)

    def plant_positions(self) -> np.ndarray:
        """(N, 2) world x, y of every present plant."""
        i, j = np.nonzero(self.present)
        x = self.plant_x[i, j]
        return np.stack([x, self.row_y(i, x) + self.plant_dy[i, j]], axis=1)

    @property
    def sown_rows(self) -> list[int]:
        return [int(i) for i in np.flatnonzero(self.sown)]

    def row_extent(self, i: int) -> tuple[float, float]:
        """x of the first and last plant of row i."""
        xs = self.plant_x[i][self.present[i]]
        return (float(xs.min()), float(xs.max())) if xs.size else (0.0, 0.0)

    def in_headland(self, x: float) -> bool:
        return x < 0.0 or x > self.config.row_length


def _label_coverage(coverage: np.ndarray, plant_x: np.ndarray, present: np.ndarray, seed_spacing: float) -> None:
    """The skeleton label covers the planted extent (in 1 cm cells), bridging short misses like a
    human labeller would, but not gaps longer than two seed spacings."""
    for i in range(coverage.shape[0]):
        xs = np.sort(plant_x[i][present[i]])
        coverage[i] = False
        if xs.size == 0:
            continue
        breaks = np.flatnonzero(np.diff(xs) > 2.5 * seed_spacing)
        starts = np.concatenate([[xs[0]], xs[breaks + 1]])
        ends = np.concatenate([xs[breaks], [xs[-1]]])
        for a, b in zip(starts, ends):
            coverage[i, int(a / 0.01) : int(math.ceil(b / 0.01)) + 1] = True


def generate_field(config: FieldConfig, seed: int) -> Field:
    rng = np.random.default_rng(seed)
    c = config
    slots = int(math.floor(c.row_length / c.seed_spacing)) + 1
    shape = (c.rows, slots)
    offsets = np.zeros(c.rows)
    if c.irregular_spacing.enabled:
        offsets = rng.normal(0, 0.04 * c.irregular_spacing.strength + 0.005, c.rows)
        offsets[0] = 0.0
    jitter_x = rng.normal(0, 0.012, shape)
    plant_x = np.arange(slots) * c.seed_spacing + jitter_x
    plant_x = np.clip(plant_x, 0.0, c.row_length)
    plant_dy = rng.normal(0, 0.008, shape)
    base_r = 0.025 + 0.11 * c.growth
    radius = base_r * rng.uniform(0.7, 1.2, shape)
    height = c.plant_height + rng.uniform(0, c.plant_height_var, shape)
    angle = np.radians(rng.uniform(-c.plant_orientation_var_deg, c.plant_orientation_var_deg, shape))
    leaves = rng.integers(4, 9, shape)
    present = rng.random(shape) > 0.04  # a few seeds never come up
    cells = int(math.ceil(c.row_length / 0.01)) + 1
    coverage = np.ones((c.rows, cells), bool)
    if c.gaps.enabled:
        for i in range(c.rows):
            n = rng.poisson(c.gaps.per_row * (0.5 + c.gaps.strength))
            for _ in range(n):
                length = rng.exponential(c.gaps.length) * (0.5 + c.gaps.strength)
                x0 = rng.uniform(0.5, max(0.6, c.row_length - 0.5 - length))
                gone = (plant_x[i] >= x0) & (plant_x[i] <= x0 + length)
                present[i, gone] = False
    sown = np.ones(c.rows, bool)
    sown[c.unsown()] = False
    present[~sown] = False  # after every draw, so a field's other rows do not depend on its tramlines
    _label_coverage(coverage, plant_x, present, c.seed_spacing)
    curve_amp = 0.0
    wavelength, phase = 20.0, 0.0
    if c.curvature.enabled:
        curve_amp = 0.05 + 0.35 * c.curvature.strength
        wavelength = rng.uniform(12, 30)
        phase = rng.uniform(0, 2 * np.pi)
    tram = np.zeros(0, np.int64)
    if c.tramlines.enabled:
        every = max(2, int(round(12 - 8 * c.tramlines.strength)))
        start = int(rng.integers(1, every + 1))
        tram = np.arange(start, c.rows - 1, every)
    weed_density = 0.03 + 0.5 * c.weeds.strength if c.weeds.enabled else 0.004
    return Field(
        c,
        seed,
        offsets,
        plant_x,
        plant_dy,
        radius,
        height,
        angle,
        leaves,
        present,
        coverage,
        curve_amp,
        wavelength,
        phase,
        tram,
        weed_density,
        sown,
    )
