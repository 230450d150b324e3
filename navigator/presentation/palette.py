"""How states are shown: the one palette of the FSM states and modes, and the label a state
carries on a timeline. The recordings use it; the supervisor serves it to the dashboard."""

from __future__ import annotations

from navigator.core.messages import SWITCH_POSITIONS, Behaviour

SWITCH_COLOURS = ((230, 159, 0), (86, 180, 233), (0, 158, 115), (240, 228, 66), (0, 114, 178), (213, 94, 0), (204, 121, 167))
STATE_COLOURS: dict[str, tuple[int, int, int]] = {
    **{s.value: rgb for s, rgb in zip(SWITCH_POSITIONS, SWITCH_COLOURS)},  # A..G
    "following": (120, 190, 90),
    "idle": (170, 170, 170),
    "manual": (70, 130, 220),
    "done": (40, 120, 200),
}
MODE_COLOURS: dict[str, tuple[int, int, int]] = {
    "idle": (150, 150, 150),
    "auto": (60, 170, 80),
    "paused": (240, 200, 60),
    "manual": (70, 130, 220),
    "estop": (220, 40, 40),
    "fault": (200, 80, 20),
    "done": (40, 120, 200),
}


def state_label(fsm_state: str | None, behaviour: Behaviour | str) -> str:
    """A state's label on a timeline: the switch's A..G, else what the navigator is doing."""
    if fsm_state:
        return fsm_state
    return {Behaviour.ROW_FOLLOWING: "following", Behaviour.MANUAL: "manual", Behaviour.DONE: "done"}.get(Behaviour(behaviour), "idle")


def hex_colour(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def palette() -> dict[str, dict[str, str]]:
    """Both palettes as CSS colours, as /api/config serves them."""
    return {"states": {k: hex_colour(v) for k, v in STATE_COLOURS.items()}, "modes": {k: hex_colour(v) for k, v in MODE_COLOURS.items()}}


def field_map(f) -> dict:
    """A field as the dashboard and the review page draw it: each sown row's end points (metres,
    in the field's frame) with its index in the field (``row_ids``), the unsown rows' lines
    (``tramlines``) and the spans around them."""
    c = f.config

    def ends(i: int, a: float, b: float) -> list[list[float]]:
        return [[round(a, 3), round(float(f.row_y(i, a)), 3)], [round(b, 3), round(float(f.row_y(i, b)), 3)]]

    rows = [ends(i, *f.row_extent(i)) for i in f.sown_rows]
    tramlines = [ends(i, 0.0, c.row_length) for i in range(f.rows) if not f.sown[i]]
    spans = {"row_spacing": c.row_spacing, "row_length": c.row_length, "headland": c.headland, "verge": c.verge}
    return {"rows": rows, "row_ids": f.sown_rows, "tramlines": tramlines, **spans, "name": c.name}
