"""Which instruction set the numba kernels were compiled for, and a suite run on other code paths.

Users' CPUs differ (AVX-512 Xeons, AVX2-only EPYC and Ryzen, older Intel), and a kernel tuned on
one can regress on another. A benchmark therefore names the host's ISA (:func:`isa_info`) and
can run a suite again in a child process whose numba generates code for another CPU
(:func:`run_with_codegen`), so that the AVX2 code is measured on any machine, beside the
native code, in one run (:func:`merge_codegens`).

``NUMBA_CPU_NAME=haswell`` alone is not AVX2 code on an AVX-512 host: numba then still passes
the *host's* feature flags to LLVM (``avx512f``, ...). A code path here sets both
``NUMBA_CPU_NAME`` and an empty ``NUMBA_CPU_FEATURES``, so that LLVM takes the named CPU's own
features.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from stereoslam.errors import ConfigError, InputError

#: the code path of the process itself
NATIVE = "native"
#: host feature flags worth naming, widest first
_FLAGS = ("avx512f", "avx512bw", "avx512vl", "avx512vnni", "avx2", "fma", "avx", "sse4.2")


def isa_info() -> dict:
    """The host CPU's vector ISA and the CPU numba generates code for in this process.

    Returns
    -------
    dict
        ``isa`` (``"avx512"``, ``"avx2"`` or ``"sse/avx"``), ``cpu_flags`` (the vector flags the
        host has), ``llvm_cpu`` (LLVM's name of the host CPU) and ``numba_codegen``
        (``"native (NAME)"``, or the ``NUMBA_CPU_NAME`` this process was started with).
    """
    import llvmlite.binding as ll

    host = ll.get_host_cpu_name()
    try:
        features = ll.get_host_cpu_features()
        flags = [f for f in _FLAGS if features.get(f)]
    except RuntimeError:  # LLVM cannot read the features of this host
        flags = []
    isa = "avx512" if "avx512f" in flags else "avx2" if "avx2" in flags else "sse/avx"
    named = os.environ.get("NUMBA_CPU_NAME")
    if named:
        extra = os.environ.get("NUMBA_CPU_FEATURES")
        codegen = named if extra == "" else f"{named} (+ {'host' if extra is None else extra} features)"
    else:
        codegen = f"{NATIVE} ({host})"
    return {"isa": isa, "cpu_flags": " ".join(flags), "llvm_cpu": host, "numba_codegen": codegen}


def parse_codegens(text: str) -> list[str]:
    """``"native,haswell"`` -> ``["native", "haswell"]``: the code paths of ``bench --codegen``.

    Parameters
    ----------
    text : str
        Comma-separated: ``native`` and LLVM CPU names (``haswell`` for AVX2,
        ``skylake-avx512``, ``znver3``, ...).

    Returns
    -------
    list of str
        Without repeats, in the given order.

    Raises
    ------
    ConfigError
        An empty list or a name that is not an LLVM CPU name's shape.

    Examples
    --------
    >>> parse_codegens("native, haswell")
    ['native', 'haswell']
    """
    names = [n.strip() for n in str(text).split(",") if n.strip()]
    if not names:
        raise ConfigError(f"--codegen needs native and/or LLVM CPU names such as haswell; got {text!r}")
    for n in names:
        if not re.fullmatch(r"[a-z0-9][a-z0-9._-]*", n):
            raise ConfigError(f"--codegen: {n!r} is not an LLVM CPU name (e.g. haswell, skylake-avx512, znver3)")
    return list(dict.fromkeys(names))


def codegen_env(codegen: str) -> dict:
    """Environment variables that make a child's numba generate code for ``codegen``.

    Parameters
    ----------
    codegen : str
        An LLVM CPU name (not ``native``).

    Returns
    -------
    dict
        ``NUMBA_CPU_NAME`` and an empty ``NUMBA_CPU_FEATURES`` (the named CPU's own features).
    """
    return {"NUMBA_CPU_NAME": codegen, "NUMBA_CPU_FEATURES": ""}


def run_with_codegen(name: str, codegen: str, *, quick: bool, repeat: int, timeout: float | None = None):
    """Run suite ``name`` in a child process whose numba compiles for ``codegen``.

    Parameters
    ----------
    name : str
        A suite of :func:`stereoslam.bench.harness.available_suites`.
    codegen : str
        An LLVM CPU name.
    quick, repeat
        As :class:`~stereoslam.bench.harness.BenchContext`.
    timeout : float, optional
        Seconds before the child is stopped.

    Returns
    -------
    SuiteResult
        The child's result (its machine record names its code path).

    Raises
    ------
    InputError
        The child failed; the message gives its last line of output.
    """
    from stereoslam.bench.harness import Case, SuiteResult

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "result.json"
        cmd = [sys.executable, "-m", "stereoslam.cli.main", "bench", name, "--repeat", str(repeat), "-q",
               "--results", str(Path(tmp) / "RESULTS.md"), "-o", str(out)] + (["--quick"] if quick else [])
        env = {**os.environ, **codegen_env(codegen)}
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout, check=False)
        if proc.returncode != 0 or not out.is_file():
            tail = (proc.stderr or proc.stdout).strip().splitlines()
            raise InputError(f"bench {name} with NUMBA_CPU_NAME={codegen} failed (exit {proc.returncode}): "
                             f"{tail[-1] if tail else 'no output'}")
        data = json.loads(out.read_text())
    return SuiteResult(data["suite"], [Case(c["name"], c["metrics"]) for c in data["cases"]], data["ratios"],
                       data["notes"], data["machine"], data["started"])


def merge_codegens(results: dict) -> object:
    """One result from runs of the same suite on several code paths.

    The first run's cases, ratios and notes come first, unchanged; the others' cases and ratios
    follow with `` [CODEGEN]`` after their names (their notes are the same and are dropped).

    Parameters
    ----------
    results : dict
        Code path -> :class:`~stereoslam.bench.harness.SuiteResult`, the native run first.

    Returns
    -------
    SuiteResult
        Its machine record gains ``codegens``, the code paths in order.
    """
    from stereoslam.bench.harness import Case, SuiteResult

    (first, base), *rest = results.items()
    merged = SuiteResult(base.suite, list(base.cases), dict(base.ratios), list(base.notes), dict(base.machine),
                         base.started)
    for codegen, r in rest:
        merged.cases += [Case(f"{c.name} [{codegen}]", c.metrics) for c in r.cases]
        merged.ratios |= {f"{k} [{codegen}]": v for k, v in r.ratios.items()}
    merged.machine["codegens"] = [base.machine.get("numba_codegen", first)] + [
        r.machine.get("numba_codegen", c) for c, r in rest]
    if rest:
        merged.notes.append(
            f"Code paths: the rows and ratios without a tag are numba's {merged.machine['codegens'][0]} code; "
            + "; ".join(f"those tagged [{c}] ran in a child process compiled for {c} (NUMBA_CPU_NAME={c} with "
                        "its own features only, so AVX2 code for haswell even on an AVX-512 host)" for c, _ in rest)
            + ".")
    return merged
