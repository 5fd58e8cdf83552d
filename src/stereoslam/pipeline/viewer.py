"""A live viewer for running pipelines (matplotlib window): left image with features, disparity,
and the trajectory so far. Keys ``1``..``9`` switch to the n-th program of the run (as listed in
its title), ``q`` stops the run after the current frame."""

from __future__ import annotations

import numpy as np

from stereoslam.errors import InputError
from stereoslam.pipeline.programs import ProgramSwitcher


class LiveViewer:
    """Shows each finished frame and turns key presses into program switches.

    Parameters
    ----------
    switcher : ProgramSwitcher
        Receives ``request(name)`` on a number key.
    interactive : bool
        Open a window (needs a display and an interactive matplotlib backend). With ``False``
        the figure is drawn off-screen, which tests and screenshots use.
    """

    def __init__(self, switcher: ProgramSwitcher, interactive: bool = True):
        import matplotlib

        if interactive:
            backend = matplotlib.get_backend().lower()
            if backend in ("agg", "pdf", "svg", "ps", "cairo", "template"):
                raise InputError(
                    "the live viewer needs a display and an interactive matplotlib backend (e.g. MPLBACKEND=TkAgg); "
                    "without one, switch programs by writing a name to the run's control file"
                )
        import matplotlib.pyplot as plt

        self.switcher = switcher
        self.programs = list(switcher.allowed)
        self.stop_requested = False
        self.fig, self.axes = plt.subplots(1, 3, figsize=(13, 4))
        self.fig.canvas.mpl_connect("key_press_event", self.on_key)
        self._path: list[np.ndarray] = []
        self._disparity_bar = None  # one colour bar, updated every frame
        self.interactive = interactive
        if interactive:
            plt.ion()
            plt.show(block=False)

    def title(self) -> str:
        keys = "  ".join(f"[{i + 1}] {p}" for i, p in enumerate(self.programs[:9]))
        return f"running: {self.switcher.current}    {keys}    [q] quit"

    def on_key(self, event) -> None:
        key = getattr(event, "key", None)
        if key is None:
            return
        if key == "q":
            self.stop_requested = True
        elif key.isdigit() and 1 <= int(key) <= min(9, len(self.programs)):
            self.switcher.request(self.programs[int(key) - 1])

    def show(self, rec) -> None:
        """Draw one finished frame record."""
        ax_img, ax_disp, ax_path = self.axes
        for ax in self.axes:
            ax.clear()
            ax.set_axis_off()
        left = rec["left"]
        ax_img.imshow(left, cmap="gray" if left.ndim == 2 else None)
        for key, colour in (("consistent", "lime"), ("features_left", "red")):
            f = rec.get(key)
            if f is not None and len(f):
                ax_img.plot(f.uv[:, 0], f.uv[:, 1], "+", color=colour, ms=4)
                break
        if rec.has("disparity"):
            from matplotlib import colormaps

            cmap = colormaps["turbo"].with_extremes(bad="black")
            im = ax_disp.imshow(np.ma.masked_invalid(rec["disparity"]), cmap=cmap)
            ax_disp.set_title("disparity (black: invalid)", fontsize=9)
            if self._disparity_bar is None:
                self._disparity_bar = self.fig.colorbar(im, ax=ax_disp, fraction=0.046, pad=0.02,
                                                        label="disparity [px]")
            else:
                self._disparity_bar.update_normal(im)
        if rec.has("T_world_cam"):
            self._path.append(rec["T_world_cam"][:3, 3].copy())
            p = np.asarray(self._path)
            ax_path.set_axis_on()
            ax_path.plot(p[:, 0], p[:, 1], "-b")
            ax_path.set_aspect("equal")
        self.fig.suptitle(self.title(), fontsize=9)
        self.fig.canvas.draw_idle()
        if self.interactive:
            import matplotlib.pyplot as plt

            plt.pause(0.001)
        if self.stop_requested:
            raise KeyboardInterrupt
