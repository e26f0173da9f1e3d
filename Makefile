# stewart_dynamics developer Makefile.
#
# ROS 2 Jazzy comes from PyPI wheels (requirements-ros.txt). Environment notes:
#  * LD_LIBRARY_PATH: the wheels ship `ros_wheels_bootstrapper.pth`, which at
#    every interpreter start re-execs Python with LD_LIBRARY_PATH extended by
#    <venv>/lib and <venv>/lib/python3.11/site-packages/ros_*.libs, guarded by
#    _ROS_WHEELS_BOOTSTRAP_COMPLETE=1. Nothing to set by hand, but if that guard
#    is inherited from ANOTHER venv's python the re-exec is skipped and the
#    native libs are not found -> we unexport it so .venv/bin/python always
#    computes its own LD_LIBRARY_PATH.
#  * AMENT_PREFIX_PATH: not needed for import/pub/sub/type support, but
#    ament_index_python (get_package_share_directory etc.) raises without it.
#    The venv prefix is itself an ament prefix (.venv/share/ament_index), so
#    we export it for test/demo/bench. colcon's setup hooks prepend the
#    install space for `make colcon` (its warning that .venv has no
#    local_setup.* file is harmless).
#  * Editable install: `pip install -e .` of a setup.py-only project with
#    setuptools+wheel present falls back to legacy `setup.py develop`, which
#    honours setup.cfg [develop] script_dir and puts the console scripts in
#    .venv/lib/stewart_dynamics (not on PATH, `make demo` breaks). So we force
#    PEP 660 (--use-pep517, --no-build-isolation with the pinned setuptools/
#    wheel) which puts them in .venv/bin. editable_mode=compat (a plain .pth
#    with the repo root) is used because the default "lenient" finder
#    snapshots the package layout at install time (installing before
#    stewart_dynamics/__init__.py existed made it a namespace package for
#    good). data_files (share/...) are NOT installed by an editable install;
#    `make colcon` gives a real install space.

PY ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
REQS := requirements.txt requirements-ros.txt requirements-dev.txt
STAMP := $(VENV)/.stamp
CB := build_colcon

unexport _ROS_WHEELS_BOOTSTRAP_COMPLETE
export AMENT_PREFIX_PATH := $(abspath $(VENV))

.PHONY: venv test demo bench colcon clean

venv: $(STAMP)

$(STAMP): $(REQS) setup.py setup.cfg package.xml Makefile
	test -x $(VPY) || $(PY) -m venv $(VENV)
	touch $(VENV)/COLCON_IGNORE
	$(VPY) -m pip install --disable-pip-version-check -q \
		-r requirements-ros.txt -r requirements.txt -r requirements-dev.txt
	$(VPY) -m pip install --disable-pip-version-check -q --no-deps --no-build-isolation --use-pep517 \
		--config-settings editable_mode=compat -e .
	$(VPY) -m pip check
	touch $@

test: venv
	$(VPY) -m pytest -q test/

demo: venv
	$(VENV)/bin/stewart-dynamics demo

bench: venv
	$(VPY) benchmarks/bench_core.py

# colcon discovers packages under --base-paths; restrict it to the repo root
# and put COLCON_IGNORE markers in .venv and build_colcon.
colcon: venv
	mkdir -p $(CB)
	touch $(CB)/COLCON_IGNORE
	$(VENV)/bin/colcon --log-base $(CB)/log build --base-paths . \
		--build-base $(CB)/build --install-base $(CB)/install
	$(VENV)/bin/colcon --log-base $(CB)/log test --base-paths . \
		--build-base $(CB)/build --install-base $(CB)/install \
		--test-result-base $(CB)/test_results
	$(VENV)/bin/colcon --log-base $(CB)/log test-result --verbose \
		--test-result-base $(CB)/test_results

clean:
	rm -rf $(VENV) $(CB) build install log *.egg-info .pytest_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
