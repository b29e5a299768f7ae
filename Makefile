# The two commands of the README are `make demo` and `make test`; both set up first.
.PHONY: setup test test-fast demo bench campaign campaign-demo faults lock clean docs docs-gen

setup:
	@scripts/bootstrap.sh

test: setup
	@scripts/run_tests.sh $(PYTEST_ARGS)

# The ROS-free core (no graph, no SITL, nothing slow), in under a minute.
test-fast: setup
	@scripts/run_tests.sh --fast $(PYTEST_ARGS)

demo: setup
	@scripts/loopback.sh python -m uav_fleet_planner.demo $(DEMO_ARGS)

bench: setup
	@scripts/loopback.sh uav-fleet bench $(BENCH_ARGS)

campaign: setup
	@scripts/loopback.sh uav-fleet campaign $(CAMPAIGN_ARGS)

campaign-demo: setup
	@scripts/loopback.sh python -m uav_fleet_planner.campaign_demo $(CAMPAIGN_DEMO_ARGS)

faults: setup
	@scripts/loopback.sh python -m uav_fleet_planner.faults $(FAULTS_ARGS)

# The manual: tables regenerated from the code (docs-gen), then built strict into site/.
docs-gen: setup
	@scripts/loopback.sh python scripts/gen_docs.py

docs: setup
	@scripts/loopback.sh python scripts/gen_docs.py --check
	@NO_MKDOCS_2_WARNING=1 .venv/bin/mkdocs build --strict --quiet

lock:
	@.venv/bin/python scripts/lock.py

clean:
	rm -rf build install log out site
