"""The installed package imports from a staged install prefix (cmake --install)."""

import os
import subprocess
import sys


def test_the_installed_package_imports(tmp_path):
    build = os.environ["INTERCEPT_BUILD_DIR"]
    subprocess.run([os.environ["CMAKE_COMMAND"], "--install", build, "--prefix", str(tmp_path)],
                   check=True, capture_output=True)
    found = [root for root, _, files in os.walk(tmp_path)
             if "__init__.py" in files and os.path.basename(root) == "intercept"]
    assert len(found) == 1, found
    site = os.path.dirname(found[0])
    # The Debian Python's package folder under the prefix (python/CMakeLists.txt).
    assert site == str(tmp_path / os.environ["INTERCEPT_PYTHON_INSTALL_DIR"])
    assert site.endswith("dist-packages")
    env = {k: val for k, val in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = site
    code = ("import intercept; assert intercept.__file__.startswith(%r); "
            "print(intercept.list()['estimators'][0])" % site)
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                         text=True, cwd=str(tmp_path)).stdout
    assert out.strip() == intercept_first_estimator()


def intercept_first_estimator():
    import intercept
    return intercept.list()["estimators"][0]
