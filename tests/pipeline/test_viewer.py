"""Keys in the live viewer switch programs (drawn off-screen here)."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.pipeline.programs import ProgramSwitcher
from stereoslam.pipeline.record import FrameRecord
from stereoslam.pipeline.viewer import LiveViewer


class _Key:
    def __init__(self, key):
        self.key = key


def test_number_keys_switch_and_q_stops():
    sw = ProgramSwitcher("a", ["a", "b", "c"])
    v = LiveViewer(sw, interactive=False)
    assert "[2] b" in v.title()
    v.on_key(_Key("3"))
    assert sw.at_frame(5) == "c" and sw.log == [(5, "c")]
    v.on_key(_Key("9"))  # no ninth program: ignored
    assert sw.at_frame(6) == "c"
    rec = FrameRecord(0, 0.0, {"left": np.zeros((8, 8), np.uint8), "disparity": np.ones((8, 8), np.float32),
                               "T_world_cam": np.eye(4)})
    v.show(rec)
    v.on_key(_Key("q"))
    with pytest.raises(KeyboardInterrupt):
        v.show(rec)


def test_interactive_viewer_needs_a_display():
    import matplotlib

    matplotlib.use("Agg")
    with pytest.raises(InputError, match="control file"):
        LiveViewer(ProgramSwitcher("a", ["a"]), interactive=True)
