"""Colour tables: the thresholds of the ChipVision2 segmentation (section 3.3).

A colour table names the white and black intensity thresholds and one hue range per colour
class on the 0..251 hue circle of :mod:`stereoslam.robocup.hsi`. It is read from TOML::

    hue_variant = "hexcone"        # or "kender-paper"
    white = 180                    # I > white  -> class "white"
    black = 40                     # I < black  -> class "black"
    min_chroma = 30                # max - min < min_chroma -> background (extension, 0 = paper)

    [classes.orange]
    id = 4
    hue = [9, 28]                  # inclusive; lo > hi wraps through 0 (the paper's "x > H or H > X")

Class IDs are 4-bit (0..15); 0 is the background class, ``white`` and ``black`` have their own
IDs. The paper has eight colour classes plus background: white, black, red, orange, green,
yellow, light blue and magenta.

References
----------
.. [1] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stereoslam._validate import check_choice, check_int
from stereoslam.errors import ConfigError, InputError
from stereoslam.io._text import load_toml, one_line

HUE_VARIANTS = ("hexcone", "kender-paper")
BACKGROUND_ID = 0
KNOWN_CLASSES = ("white", "black", "red", "orange", "green", "yellow", "light_blue", "magenta")


@dataclass(frozen=True)
class ColourClass:
    """One hue-range colour class.

    Attributes
    ----------
    name : str
        One of ``KNOWN_CLASSES`` other than white/black.
    id : int
        4-bit class ID, 1..15.
    hue_lo, hue_hi : int
        Inclusive hue range on 0..251; ``hue_lo > hue_hi`` wraps through 0.
    """

    name: str
    id: int
    hue_lo: int
    hue_hi: int

    def __post_init__(self):
        if self.name not in KNOWN_CLASSES or self.name in ("white", "black"):
            allowed = ", ".join(c for c in KNOWN_CLASSES if c not in ("white", "black"))
            raise ConfigError(f"unknown colour class {self.name!r}; expected one of {allowed}")
        object.__setattr__(self, "id", check_int(f"class {self.name!r}: id (4 bits, 0 = background)", self.id, 1, 15))
        for name in ("hue_lo", "hue_hi"):
            object.__setattr__(self, name, check_int(f"class {self.name!r}: {name}", getattr(self, name), 0, 251))

    def hues(self) -> np.ndarray:
        """The hue values (int array) covered by this class."""
        if self.hue_lo <= self.hue_hi:
            return np.arange(self.hue_lo, self.hue_hi + 1)
        return np.concatenate([np.arange(self.hue_lo, 252), np.arange(0, self.hue_hi + 1)])


def _default_classes() -> tuple[ColourClass, ...]:
    return (
        ColourClass("red", 3, 238, 8),
        ColourClass("orange", 4, 9, 28),
        ColourClass("yellow", 6, 29, 55),
        ColourClass("green", 5, 56, 115),
        ColourClass("light_blue", 7, 116, 170),
        ColourClass("magenta", 8, 185, 237),
    )


@dataclass(frozen=True)
class ColourTable:
    """Thresholds of the segmentation (ChipVision2, section 3.3).

    Attributes
    ----------
    white, black : int
        Intensity thresholds on I = (R + G + B) // 3: I > white is white, I < black is black.
    min_chroma : int
        Pixels with max(R,G,B) - min(R,G,B) < min_chroma are background. The paper has no
        saturation test (0 reproduces it); a small value keeps grey walls out of the hue classes.
    classes : tuple of ColourClass
        Non-overlapping hue ranges.
    hue_variant : str
        "hexcone" (consistent table, default) or "kender-paper" (as printed in the ChipVision2 paper).
    white_id, black_id : int
        Class IDs of white and black.
    """

    white: int = 180
    black: int = 40
    min_chroma: int = 30
    classes: tuple[ColourClass, ...] = field(default_factory=_default_classes)
    hue_variant: str = "hexcone"
    white_id: int = 1
    black_id: int = 2

    def __post_init__(self):
        check_choice("hue_variant", self.hue_variant, HUE_VARIANTS)
        for name in ("white", "black", "min_chroma"):
            object.__setattr__(self, name, check_int(f"{name} threshold", getattr(self, name), 0, 255))
        if self.black > self.white:
            raise ConfigError(f"black threshold ({self.black}) must not exceed white threshold ({self.white})")
        ids = {"white": self.white_id, "black": self.black_id}
        for c in self.classes:
            if c.name in ids:
                raise ConfigError(f"colour class {c.name!r} is listed twice")
            ids[c.name] = c.id
        for k, v in ids.items():
            ids[k] = check_int(f"class {k!r}: id", v, 1, 15)
        seen: dict[int, str] = {}
        for k, v in ids.items():
            if v in seen:
                raise ConfigError(f"classes {seen[v]!r} and {k!r} share the id {v}")
            seen[v] = k
        owner: dict[int, str] = {}
        for c in self.classes:
            for hv in c.hues().tolist():
                if hv in owner:
                    raise ConfigError(
                        f"hue ranges of classes {owner[hv]!r} and {c.name!r} overlap (both contain hue {hv})"
                    )
                owner[hv] = c.name

    # ------------------------------------------------------------------------------------------
    def class_id(self, name: str) -> int:
        """ID of the class ``name``; raises :class:`InputError` for a class not in the table."""
        ids = self.ids()
        if name not in ids:
            raise InputError(f"unknown colour class {name!r}; this table has {', '.join(sorted(ids))}")
        return ids[name]

    def ids(self) -> dict[str, int]:
        out = {"background": BACKGROUND_ID, "white": self.white_id, "black": self.black_id}
        out.update({c.name: c.id for c in self.classes})
        return out

    def names(self) -> dict[int, str]:
        return {v: k for k, v in self.ids().items()}

    def hue_lut(self) -> np.ndarray:
        """(252,) uint8: class ID of every hue (0 = background); a read-only cached array."""
        lut = self.__dict__.get("_lut")
        if lut is None:
            lut = np.zeros(252, np.uint8)
            for c in self.classes:
                lut[c.hues()] = c.id
            lut.flags.writeable = False
            self.__dict__["_lut"] = lut  # frozen dataclass: cache outside __setattr__
        return lut

    # ------------------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict, source: str = "colour table") -> ColourTable:
        """Build from the TOML layout described in the module docstring.

        Parameters
        ----------
        data : dict
            The parsed TOML.
        source : str
            Where it came from (the file), the start of every message.

        Returns
        -------
        ColourTable

        Raises
        ------
        ConfigError
            Unknown keys, values of the wrong type or impossible thresholds and classes; one
            line starting with ``source``.
        """
        try:
            return cls._from_dict(data, source)
        except ConfigError as exc:
            text = str(exc)
            raise ConfigError(one_line(text if text.startswith(source) else f"{source}: {text}", 300)) from None

    @classmethod
    def _from_dict(cls, data, source: str) -> ColourTable:
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: expected a table; got {type(data).__name__}")
        known = {"hue_variant", "white", "black", "min_chroma", "classes", "white_id", "black_id"}
        extra = set(data) - known
        if extra:
            raise ConfigError(f"{source}: unknown keys {sorted(extra)}; expected some of {sorted(known)}")
        kwargs = {k: data[k] for k in known - {"classes"} if k in data}
        for k, v in kwargs.items():
            if k != "hue_variant" and (not isinstance(v, int) or isinstance(v, bool)):
                raise ConfigError(f"{source}: {k} must be an integer; got {v!r}")
        if "classes" in data:
            classes = []
            raw = data["classes"]
            if not isinstance(raw, dict):
                raise ConfigError(f"{source}: [classes] must be a table of tables")
            for name, spec in raw.items():
                if not isinstance(spec, dict) or "id" not in spec or "hue" not in spec:
                    raise ConfigError(f"{source}: class {name!r} needs 'id' and 'hue = [lo, hi]'")
                hue = spec["hue"]
                if not (isinstance(hue, list) and len(hue) == 2 and all(isinstance(h, int) for h in hue)):
                    raise ConfigError(f"{source}: class {name!r}: hue must be [lo, hi] integers; got {hue!r}")
                classes.append(ColourClass(name, spec["id"], hue[0], hue[1]))
            kwargs["classes"] = tuple(classes)
        return cls(**kwargs)

    def to_toml(self) -> str:
        lines = [
            f'hue_variant = "{self.hue_variant}"',
            f"white = {self.white}",
            f"black = {self.black}",
            f"min_chroma = {self.min_chroma}",
            f"white_id = {self.white_id}",
            f"black_id = {self.black_id}",
        ]
        for c in self.classes:
            lines += ["", f"[classes.{c.name}]", f"id = {c.id}", f"hue = [{c.hue_lo}, {c.hue_hi}]"]
        return "\n".join(lines) + "\n"


def load_colour_table(path: str | Path) -> ColourTable:
    """Read a colour table TOML file (layout in the module docstring).

    Parameters
    ----------
    path : str or Path
        TOML file.

    Returns
    -------
    ColourTable

    Raises
    ------
    ConfigError
        The file does not exist or is binary, not UTF-8 or not valid TOML, unknown keys, values
        of the wrong type or impossible thresholds; one line naming the file and the key.
    """
    return ColourTable.from_dict(load_toml(path, "colour table file", error=ConfigError), source=str(path))
