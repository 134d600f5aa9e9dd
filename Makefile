# loadopt_ros: every target sets itself up first (scripts/bootstrap.sh is idempotent, seconds when
# nothing changed) and runs with env.sh sourced. Loopback-only DDS unless you say otherwise.
SHELL := /bin/bash
ROBOT ?= yumi_right
PARAMS ?= config/$(ROBOT).yaml
ENV := source ./env.sh && export ROS_AUTOMATIC_DISCOVERY_RANGE=$${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
PYTEST_ARGS ?= -q -p no:cacheprovider

.PHONY: setup run demo test bench colcon-check example sim-demo clean

setup:
	@bash scripts/bootstrap.sh

## The node serving ComputeBestConfiguration for $(ROBOT) (Ctrl-C stops it).
run: setup
	@$(ENV) && exec loadopt_node --ros-args --params-file $(PARAMS)

## Starts the node, makes one call from a second process, prints the answer, stops the node.
demo: setup
	@$(ENV) && python scripts/demo.py --params-file $(PARAMS)

## The whole test suite (unit, node over real DDS on loopback, colcon build check).
test: setup
	@$(ENV) && python -m pytest test $(PYTEST_ARGS)

## Benchmarks (solver quality and speed, node round trip); results in docs/benchmarks.md.
bench: setup
	@$(ENV) && python -m bench.solver_bench && python -m bench.node_bench

## colcon build of both packages in a throw-away workspace, the way a ROS user would.
colcon-check: setup
	@$(ENV) && bash scripts/colcon_check.sh

## The method's worked example on the YuMi model -> docs/seed-example.md and docs/img/.
example: setup
	@$(ENV) && python scripts/seed_example.py

## The robot in MuJoCo: start posture vs the service's answer, torques measured, offline and
## over ROS (the simulated robot as a process; docs/sim.md).
sim-demo: setup
	@$(ENV) && loadopt sim --path examples/yumi_path_press_edge.yaml && python scripts/sim_demo.py --follow

clean:
	rm -rf build install .stamps env.sh
