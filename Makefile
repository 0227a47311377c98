# Thin wrapper over CMake. Every target installs missing Debian packages first.
BUILD      ?= build
TEST_BUILD ?= build-test
DEB_BUILD  ?= build-deb
JOBS       ?= $(shell nproc 2>/dev/null || echo 2)
PORT       ?= 8080
# make install [PREFIX=/opt/railimpact]: the configured prefix (/usr/local) unless given
PREFIX     ?=

.PHONY: all deps deps-test build run test bench install deb clean

all: build

deps:
	@sh scripts/setup-deps.sh build

deps-test:
	@sh scripts/setup-deps.sh test

build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD) -j$(JOBS)

run: build
	./$(BUILD)/server/railimpactd --listen 127.0.0.1 --port $(PORT)

# ASan + UBSan build, whole suite through ctest.
test: deps-test
	cmake -S . -B $(TEST_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRI_SANITIZE=ON -DRI_TESTS=ON
	cmake --build $(TEST_BUILD) -j$(JOBS)
	cd $(TEST_BUILD) && ctest --output-on-failure -j$(JOBS) --timeout 600

bench: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DRI_BENCH=ON
	cmake --build $(BUILD) -j$(JOBS)
	@for b in $(BUILD)/tests/bench/bench_*; do [ -x "$$b" ] && "$$b"; done

# library, headers, railimpact.pc, CMake package, CLI, daemon, man pages, systemd unit
install: build
	cmake --install $(BUILD) $(if $(PREFIX),--prefix $(PREFIX))

# Debian package from a Release build for /usr: $(DEB_BUILD)/railimpact_<version>_<arch>.deb
deb: deps
	cmake -S . -B $(DEB_BUILD) -DCMAKE_BUILD_TYPE=Release -DRI_TESTS=OFF -DCMAKE_INSTALL_PREFIX=/usr
	cmake --build $(DEB_BUILD) -j$(JOBS)
	cd $(DEB_BUILD) && cpack -G DEB

clean:
	rm -rf $(BUILD) $(TEST_BUILD) $(DEB_BUILD)
