# hexmap: the two commands a fresh Debian 12 machine needs are `make demo` and `make test`.
BUILD ?= build
JOBS ?= 2
DEBS := cmake g++ make libeigen3-dev libnanoflann-dev libvtk9-dev libcli11-dev nlohmann-json3-dev \
        libtbb-dev libgtest-dev libgmock-dev libbenchmark-dev xvfb xauth calculix-ccx python3-meshio \
        python3-vtk9 python3-numpy
EXAMPLE := examples/phalanx
DEMO_OUT ?= demo-output
# `make install` puts the tool at $(DESTDIR)$(PREFIX)/bin/hexmap.
PREFIX ?= /usr/local

.PHONY: deps configure build install demo test test-slow bench clean

deps:
	@missing=$$(for p in $(DEBS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "Installing Debian packages:" $$missing; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi

configure: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)

build: configure
	cmake --build $(BUILD) -j $(JOBS)

install: configure
	cmake --build $(BUILD) -j $(JOBS) --target hexmap_cli
	DESTDIR="$(DESTDIR)" cmake --install $(BUILD) --prefix "$(PREFIX)"

demo: configure
	cmake --build $(BUILD) -j $(JOBS) --target hexmap_cli
	$(BUILD)/hexmap run --template $(EXAMPLE)/1P_4Box_Gaus05Hypercube.vtk \
	  --template-surface $(EXAMPLE)/iafemesh_1P-SC05030303R_hexmesh_boundary.stl \
	  --target $(EXAMPLE)/opensim_mobl_r_index_proximal.stl --elements 5000 -o $(DEMO_OUT) --force \
	  || { rc=$$?; [ $$rc -eq 7 ] && echo "(exit 7: a valid mesh, some goal of the verdict missed; see $(DEMO_OUT)/report.md)" \
	       || exit $$rc; }
	@echo "Outputs in $(DEMO_OUT)/: blocks.vtk (mapped building blocks), mesh.vtu (ParaView), mesh.inp"
	@echo "(Abaqus/CalculiX), report.md and report.json (every figure), figures/ (pictures)."

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) -LE slow

test-slow: build
	cd $(BUILD) && ctest --output-on-failure -L slow

bench: build
	$(BUILD)/bench/hexmap_bench
	$(BUILD)/bench/hexmap_bench_correspondence

clean:
	rm -rf $(BUILD)
