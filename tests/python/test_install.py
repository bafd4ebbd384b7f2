"""`cmake --install` into a temporary prefix: the binary finds its plot scripts
relative to itself (no source tree, no $QCAR_TOOLS_DIR), and the installed
package imports and runs."""
import os
import shutil
import subprocess
import sys

import pytest

BUILD = os.environ.get("QCAR_BUILD_DIR")


@pytest.fixture(scope="module")
def prefix(tmp_path_factory):
    if not BUILD:
        pytest.skip("QCAR_BUILD_DIR not set (run through ctest)")
    prefix = tmp_path_factory.mktemp("prefix")
    result = subprocess.run(["cmake", "--install", BUILD, "--prefix", str(prefix)], capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    return prefix


def clean_env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("QCAR_TOOLS_DIR", "PYTHONPATH", "QCAR_PYTHON")}
    env.update(extra)
    return env


def test_layout(prefix):
    for path in ("bin/qcar", "share/qcar/tools/plot_fit.py", "share/qcar/tools/qcar_plot.py",
                 "share/qcar/presets/light.json", "share/qcar/presets/paper_spring_nonlinear.json",
                 "share/qcar/examples/spring_rig.csv", "share/qcar/examples/SOURCE.md",
                 "lib/python3/dist-packages/qcar/__init__.py"):
        assert (prefix / path).exists(), path
    assert list((prefix / "lib/python3/dist-packages/qcar").glob("_qcar*.so"))


def test_installed_binary_draws_a_fit(prefix, tmp_path):
    # Run from elsewhere, with the source tree out of reach of the binary's
    # own directory: the plot script must come from PREFIX/share/qcar/tools.
    data = prefix / "share/qcar/examples/spring_rig.csv"
    plot = tmp_path / "fit.png"
    result = subprocess.run([str(prefix / "bin/qcar"), "fit", str(data), "--x", "deflection", "--y", "force",
                             "--component", "spring", "--plot", str(plot), "--json", str(tmp_path / "fit.json")],
                            capture_output=True, text=True, timeout=300, env=clean_env(), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Without the scripts the error says where they were looked for.
    shutil.move(str(prefix / "share/qcar/tools"), str(prefix / "share/qcar/tools-moved"))
    try:
        failed = subprocess.run([str(prefix / "bin/qcar"), "fit", str(data), "--x", "deflection", "--y", "force",
                                 "--plot", str(tmp_path / "again.png")], capture_output=True, text=True, timeout=300,
                                env=clean_env(), cwd=tmp_path)
        assert failed.returncode == 2 and "share/qcar/tools/plot_fit.py not found" in failed.stderr
    finally:
        shutil.move(str(prefix / "share/qcar/tools-moved"), str(prefix / "share/qcar/tools"))


def test_installed_package_imports_and_fits(prefix, tmp_path):
    site = prefix / "lib/python3/dist-packages"
    code = ("import qcar, json; t = qcar.read_csv(%r); f = qcar.fit(t['deflection'], t['force'], x_unit='mm', "
            "component='spring'); print(qcar.__file__); print(f.degree)" % str(prefix / "share/qcar/examples/spring_rig.csv"))
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                            env=clean_env(PYTHONPATH=str(site)), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    where, degree = result.stdout.split()
    assert where.startswith(str(site)) and degree == "4"
