"""The one exception family of stereoslam.

Every error a user can cause derives from :class:`StereoSLAMError`. Messages say what was
expected and what came, e.g. ``left and right images must have the same shape; got (480, 640)
and (480, 641)``. The CLI maps :class:`InputError`, :class:`DatasetError` and
:class:`CalibrationError`/:class:`ConfigError` to exit code 2 and the rest to exit code 1.

Which class: a config field (dataclass, TOML key, CLI option) -> :class:`ConfigError`; an array
argument -> :class:`InputError`; a file or dataset folder -> :class:`DatasetError`. Lost visual
tracking is not an error: the direct SLAM reports it per frame (``tracked``) and relocalises.
"""


class StereoSLAMError(Exception):
    """Base class of every error stereoslam raises on purpose."""

    exit_code = 1


class InputError(StereoSLAMError, ValueError):
    """An argument has the wrong shape, dtype, range or value."""

    exit_code = 2


class ConfigError(InputError):
    """A configuration (dataclass, TOML file, CLI flag) names an impossible value."""


class DatasetError(StereoSLAMError):
    """A dataset folder or file is missing, malformed or inconsistent."""

    exit_code = 2


class CalibrationError(StereoSLAMError):
    """Calibration could not be done from the given views or files."""

    exit_code = 2


class DatasetWarning(UserWarning):
    """A dataset lacks a file and a documented default stands in (e.g. KITTI's 10 Hz for a
    missing ``times.txt``); the CLI prints it as one line."""


class MissingExtraError(StereoSLAMError, ImportError):
    """An optional dependency is not installed; the message names the extra to install."""

    exit_code = 2


def require_extra(module: str, extra: str):
    """Import an optional dependency or raise :class:`MissingExtraError` naming the extra.

    Parameters
    ----------
    module : str
        Importable module name, e.g. ``"gtsam"``.
    extra : str
        The stereoslam extra providing it, e.g. ``"slam"``.
    """
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtraError(
            f"{module} is needed here but is not installed; install it with "
            f"`pip install 'stereoslam[{extra}]'`"
        ) from exc
