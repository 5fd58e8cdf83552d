"""Code paths of the benchmarks: the ISA is named, and a child process really compiles for the named CPU."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from stereoslam.bench import _codegen
from stereoslam.bench.harness import SuiteResult, to_markdown
from stereoslam.errors import ConfigError, InputError


def test_codegens_are_parsed_and_checked():
    assert _codegen.parse_codegens("native,haswell, native") == ["native", "haswell"]
    with pytest.raises(ConfigError, match="--codegen needs"):
        _codegen.parse_codegens(" , ")
    with pytest.raises(ConfigError, match="not an LLVM CPU name"):
        _codegen.parse_codegens("native,Has well;rm")


def test_a_child_compiles_for_the_named_cpu_with_its_own_features_only():
    code = ("import json; from numba.core.registry import cpu_target; from stereoslam.bench._codegen import isa_info;"
            "cg = cpu_target.target_context.codegen();"
            "print(json.dumps([cg._get_host_cpu_name(), cg._get_host_cpu_features(), isa_info()['numba_codegen']]))")
    env = {**os.environ, **_codegen.codegen_env("haswell")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    # an empty feature string: LLVM takes haswell's own (AVX2, FMA), never the host's AVX-512 flags
    assert json.loads(out) == ["haswell", "", "haswell"]


def test_the_host_isa_is_named_in_every_result():
    info = _codegen.isa_info()
    assert info["isa"] in ("avx512", "avx2", "sse/avx")
    assert (info["isa"] == "avx512") == ("avx512f" in info["cpu_flags"].split())
    md = to_markdown(SuiteResult("fake"))
    assert f"{info['isa'].upper()}; numba code: " in md


def test_runs_on_two_code_paths_merge_into_one_table():
    a = SuiteResult("s", machine={"numba_codegen": "native (znver3)", "isa": "avx2"})
    a.add("sad", ms=10.0)
    a.ratios["sad / cv2"] = 1.5
    a.notes.append("n")
    b = SuiteResult("s", machine={"numba_codegen": "haswell", "isa": "avx2"})
    b.add("sad", ms=11.0)
    b.ratios["sad / cv2"] = 1.6
    b.notes.append("n")
    m = _codegen.merge_codegens({"native": a, "haswell": b})
    assert [(c.name, c.metrics) for c in m.cases] == [("sad", {"ms": 10.0}), ("sad [haswell]", {"ms": 11.0})]
    assert m.ratios == {"sad / cv2": 1.5, "sad / cv2 [haswell]": 1.6}
    assert m.machine["codegens"] == ["native (znver3)", "haswell"]
    assert m.notes[0] == "n" and len(m.notes) == 2 and "[haswell]" in m.notes[1]
    assert "numba code: native (znver3), haswell" in to_markdown(m)
    assert _codegen.merge_codegens({"native": a}).notes == ["n"]  # one path: nothing added


def test_a_failing_child_is_one_line():
    with pytest.raises(InputError, match=r"bench no-such-suite with NUMBA_CPU_NAME=haswell failed \(exit 2\): "
                                         r".*unknown benchmark suite"):
        _codegen.run_with_codegen("no-such-suite", "haswell", quick=True, repeat=1)
