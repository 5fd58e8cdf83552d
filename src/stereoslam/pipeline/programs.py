"""Named programs: pipelines that a running pipeline can switch between at a frame boundary
without restarting its source, as ChipVision2 switches its FPGA programs.

A program is a list of ``(stage name, parameters)``. Switching is done by writing a program name
into the run's control file (``<out>/control``, or ``--control FILE``), or by a key in the live
viewer; :class:`ProgramSwitcher` polls it once per frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from stereoslam.errors import ConfigError


@dataclass(frozen=True)
class Program:
    name: str
    description: str
    stages: tuple[tuple[str, dict], ...]


def _p(name, description, *stages) -> Program:
    return Program(name, description, tuple((s, dict(o)) if isinstance(s, str) else s for s, o in stages))


PROGRAMS: dict[str, Program] = {
    p.name: p
    for p in [
        _p("disparity", "rectify, dense SGM disparity, coloured point cloud",
           ("rectify", {}), ("disparity", {"method": "sgm"}), ("cloud", {}),
           ("write_disparity", {"every": 10}), ("write_cloud", {"every": 10})),
        _p("sad", "rectify, SAD block matching (Kalomiros & Lygouras; Small Humanoid Robots)",
           ("rectify", {}), ("disparity", {"method": "sad"}), ("write_disparity", {"every": 10})),
        _p("mldp", "rectify, maximum-likelihood DP stereo (Kalomiros & Lygouras, after Cox et al.)",
           ("rectify", {}), ("disparity", {"method": "mldp"}), ("write_disparity", {"every": 10})),
        _p("features", "Prewitt-AND corners, SAD disparity, left-right feature check, triangulation",
           ("rectify", {}), ("features", {"detector": "prewitt"}), ("disparity", {"method": "sad"}),
           ("consistency", {}), ("triangulate", {}), ("write_features", {})),
        _p("sparse", "Shi-Tomasi points matched by census/Hamming along the scanline (Significant Points FPGA)",
           ("rectify", {}), ("sparse", {"detector": "shi-tomasi"}), ("triangulate", {}), ("write_features", {})),
        _p("fastslam", "Kalomiros & Lygouras: corners, disparity, feature check, FastSLAM with 10 particles "
                       "(wheel odometry from the source or fastslam.odometry=FILE)",
           ("rectify", {}), ("features", {"detector": "prewitt"}), ("disparity", {"method": "sad"}),
           ("consistency", {}), ("fastslam", {"particles": 10}), ("write_trajectory", {})),
        _p("vo", "Boikos & Bouganis: semi-dense direct visual odometry; the files of `stereoslam vo`",
           ("rectify", {}), ("vo", {}), ("write_trajectory", {})),
        _p("robocup", "ChipVision2: colour segmentation, ball and line finders",
           ("robocup", {"program": "ball-lines"})),
        _p("landmarks", "Small Humanoid Robots: self-similar landmark detection (Scharstein-Briggs)",
           ("landmarks", {})),
    ]
}


def get_program(name: str) -> Program:
    """The built-in program called ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`PROGRAMS`.

    Returns
    -------
    Program

    Raises
    ------
    ConfigError
        Unknown name; the message lists the known programs.
    """
    if name not in PROGRAMS:
        raise ConfigError(f"unknown program {name!r}; known programs: {', '.join(PROGRAMS)}")
    return PROGRAMS[name]


#: A control file holds one program name; more than this is not one.
_MAX_CONTROL_BYTES = 256


class ProgramSwitcher:
    """Decides, once per frame, which program runs. Requests come from :meth:`request` (the live
    viewer's keys) or from a control file holding a program name (polled by modification time)."""

    def __init__(self, initial: str, allowed, control_file: Path | None = None):
        self.allowed = list(allowed)
        if initial not in self.allowed:
            raise ConfigError(f"unknown program {initial!r}; known programs: {', '.join(self.allowed)}")
        self.current = initial
        self.control_file = None if control_file is None else Path(control_file)
        self._mtime = None
        self._pending: str | None = None
        self.log: list[tuple[int, str]] = []
        self.rejected: list[str] = []

    def request(self, name: str) -> None:
        """Ask for ``name`` from the next frame on.

        Unknown names are logged in :attr:`rejected`, not raised: a typo in a control file must not
        stop a robot.

        Parameters
        ----------
        name : str
            A program name.
        """
        if name in self.allowed:
            self._pending = name
        else:
            self.rejected.append(name)

    def _poll_file(self) -> None:
        if self.control_file is None:
            return
        try:
            st = self.control_file.stat()
        except OSError:
            return
        if self._mtime is not None and st.st_mtime_ns == self._mtime:
            return
        self._mtime = st.st_mtime_ns
        try:
            with open(self.control_file, "rb") as fh:
                raw = fh.read(_MAX_CONTROL_BYTES + 1)
        except OSError:  # a folder, or removed since the stat
            return
        try:
            name = raw.decode("utf-8").strip()
        except UnicodeDecodeError:
            name = None
        if name is None or len(raw) > _MAX_CONTROL_BYTES or not name.isprintable():
            name = repr(raw[:40])  # no program name (binary, several lines): rejected like any unknown name
        if name and name != self.current:
            self.request(name)

    def at_frame(self, index: int) -> str:
        """The program for frame ``index`` (polls the control file first).

        Parameters
        ----------
        index : int
            The frame about to run; a switch is logged as ``(index, name)`` in :attr:`log`.

        Returns
        -------
        str
            The program name.
        """
        self._poll_file()
        if self._pending is not None and self._pending != self.current:
            self.current = self._pending
            self.log.append((index, self.current))
        self._pending = None
        return self.current
