"""Benchmark suites run by ``stereoslam bench SUITE``; each module exposes ``run(ctx) -> SuiteResult``.

Every suite runs its peer (OpenCV, a plain-numpy version, the paper's figure) in the same process
and reports the ratio, because absolute times on shared machines drift. The harness gives them
one wall-clock timer (:func:`time_call`), one CPU timer (:func:`cpu_time`), peak memory, the
Middlebury Motorcycle pair (:func:`motorcycle`) and the JSON / ``benchmarks/RESULTS.md`` output.

Modules
-------
harness
    :class:`BenchContext`, :class:`SuiteResult`, the timers and :func:`run_suite`.
peers
    The plain-numpy peers the suites time; the tests pin the numba kernels to them.
stereo, sparse, features, pipeline, vo, fastslam, sim, hw, robocup, landmarks, calibration
    The suites (:func:`available_suites` lists them).
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "harness": ["BenchContext", "SuiteResult", "Case", "Timing", "CpuTiming", "time_call", "cpu_time",
                "peak_memory", "machine_info", "motorcycle", "available_suites", "run_suite", "save_json",
                "write_results_md", "to_markdown", "print_result"],
}, submodules=["harness", "peers"])
