# The two commands of the README, plus benchmarks. Each sets up .venv from uv.lock first.
.PHONY: demo test test-fast bench venv clean

demo:
	@scripts/bootstrap.sh
	.venv/bin/omniclone demo --out outputs/demo

# Two parts: everything but the wall-clock timing checks on TEST_WORKERS processes (whole modules per
# worker, so module fixtures run once), then the `realtime` checks alone on a quiet machine.
TEST_WORKERS ?= 2

test:
	@scripts/bootstrap.sh --extra test
	OMP_NUM_THREADS=1 .venv/bin/python -m pytest -m "not realtime" -n $(TEST_WORKERS) --dist loadscope
	OMP_NUM_THREADS=1 .venv/bin/python -m pytest -m realtime

test-fast:
	@scripts/bootstrap.sh --extra test
	OMP_NUM_THREADS=1 .venv/bin/python -m pytest -m "not slow and not realtime" -n $(TEST_WORKERS) --dist loadscope
	OMP_NUM_THREADS=1 .venv/bin/python -m pytest -m "realtime and not slow"

bench:
	@scripts/bootstrap.sh
	@for b in benchmarks/[a-z]*.py; do echo "== $$b"; OMP_NUM_THREADS=1 .venv/bin/python $$b || exit 1; done

venv:
	@scripts/bootstrap.sh --extra test

clean:
	rm -rf .venv .tools outputs .pytest_cache
