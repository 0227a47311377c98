# Thin wrapper over CMake. Every target installs missing Debian packages first.
BUILD      ?= build
TEST_BUILD ?= build-test
JOBS       ?= $(shell nproc 2>/dev/null || echo 2)
PORT       ?= 8080

.PHONY: all deps deps-test build run test bench clean

all: build

deps:
	@sh scripts/setup-deps.sh build

deps-test:
	@sh scripts/setup-deps.sh test

build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD) -j$(JOBS)

run: build
	./$(BUILD)/server/railimpactd --listen 127.0.0.1 --port $(PORT) --static-dir dashboard

# ASan + UBSan build, whole suite through ctest.
test: deps-test
	cmake -S . -B $(TEST_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRI_SANITIZE=ON -DRI_TESTS=ON
	cmake --build $(TEST_BUILD) -j$(JOBS)
	cd $(TEST_BUILD) && ctest --output-on-failure -j$(JOBS) --timeout 600

bench: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DRI_BENCH=ON
	cmake --build $(BUILD) -j$(JOBS)
	@for b in $(BUILD)/tests/bench/bench_*; do [ -x "$$b" ] && "$$b"; done

clean:
	rm -rf $(BUILD) $(TEST_BUILD)
