# yadelbm: the two commands a user needs are `make demo` and `make test`.
# Both install missing Debian packages (as root), configure, build and run.
BUILD ?= build
JOBS ?= 2
PY := /usr/bin/python3
CMAKE_FLAGS ?= -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=$(PY) $(EXTRA_CMAKE_FLAGS)
export OMP_NUM_THREADS ?= 2

.PHONY: all deps configure build test demo suffusion channel validate bench sanitize noomp mpi clean

all: build

$(BUILD)/.deps-ok: scripts/install-deps.sh
	./scripts/install-deps.sh
	@mkdir -p $(BUILD) && touch $@

deps: $(BUILD)/.deps-ok

$(BUILD)/CMakeCache.txt: $(BUILD)/.deps-ok CMakeLists.txt
	cmake -S . -B $(BUILD) $(CMAKE_FLAGS)

configure: $(BUILD)/CMakeCache.txt

build: configure
	cmake --build $(BUILD) -j$(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j1

# The main job: case 1 of the paper (horizontal flow, I = 1, sigma_v = 0.1 MPa) at the quick
# scale, end to end (sample preparation, suffusion, detachment analyzers), into
# out/suffusion/case1_quick/ (doc/suffusion.md). About 3 minutes on 2 idle cores.
demo: build
	PYTHONPATH=$(BUILD)/python yade -j2 -n -x scripts/suffusion.py

suffusion: demo

# Pressure-driven flow through a periodic array of fixed spheres (fluid only), into out/channel.
channel: build
	PYTHONPATH=$(BUILD)/python $(PY) scripts/demo_channel.py --out out/channel

validate: build
	@mkdir -p out/validation
	@# the report reads every case file there: none left from an earlier run
	rm -f out/validation/*.json
	@# a failed case does not stop the others: validation_report.py ends with the failures
	-$(BUILD)/tests/lbm_validate out/validation
	for c in "E1 8 10" "E1 8 1" "E1 12 10" "E4 8 10" "E4 12 10"; do \
	  set -- $$c; PYTHONPATH=$(BUILD)/python yade -n -x scripts/settling_sphere.py $$1 $$2 $$3 \
	    out/validation/settling_$$1_D$$2_N$$3.json || exit 1; done
	$(PY) scripts/validation_report.py out/validation doc/validation.md

# Roofline table, speed against error, paper-scale coupled step, exchange floor, suffusion profile
# -> out/bench/, doc/performance.md and doc/performance_lattice.md (about 25 minutes on 2 cores, plus the preparation of the
# paper-scale sample the first time, which bench/coupled_step.py makes and saves in
# out/suffusion/samples; BENCH_QUICK=--quick skips D = 24 in the speed/error sweep).
bench: build
	$(BUILD)/bench/lbm_bench
	$(PY) bench/speed_vs_error.py $(BUILD) $(BENCH_QUICK)
	OMP_NUM_THREADS=2 $(BUILD)/bench/geometry_bench paper
	PYTHONPATH=$(BUILD)/python yade -j2 -n -x bench/coupled_step.py 5
	PYTHONPATH=$(BUILD)/python yade -n -x bench/exchange_floor.py
	for m in pwave stiffness; do PYTHONPATH=$(BUILD)/python yade -j1 -n -x bench/suffusion_profile.py dem_dt=$$m || exit 1; done
	{ printf '%s\n%s\n\n```\n' 'Produced by: `make bench` (`OMP_NUM_THREADS=2 ./build/bench/psc_bench`: N = 120, 15 steps; also writes out/bench/psc.json).' \
	  'Shared 2-core machine: only the ratios within one run are meaningful.'; \
	  OMP_NUM_THREADS=2 $(BUILD)/bench/psc_bench; echo '```'; } > doc/psc_cost.md
	$(PY) bench/performance_report.py doc/performance.md

# The C++ tests under AddressSanitizer and UndefinedBehaviorSanitizer, in their own build folder.
SAN_BUILD ?= build-asan
sanitize: deps
	cmake -S . -B $(SAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DYADELBM_PYTHON=OFF -DYADELBM_BENCH=OFF \
	  -DYADELBM_NATIVE=OFF -DYADELBM_WERROR=ON \
	  -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
	cmake --build $(SAN_BUILD) -j$(JOBS)
	cd $(SAN_BUILD) && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure -j1

# The build without OpenMP (one thread; the parallel loops' pragmas are ignored), with the Python
# module, in its own build folder; its C++ and Python tests (CI runs it after make sanitize).
NOOMP_BUILD ?= build-noomp
noomp: deps
	cmake -S . -B $(NOOMP_BUILD) -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=$(PY) -DYADELBM_OPENMP=OFF \
	  -DYADELBM_BENCH=OFF -DYADELBM_WERROR=ON
	cmake --build $(NOOMP_BUILD) -j$(JOBS)
	cd $(NOOMP_BUILD) && ctest --output-on-failure -j1 -R "^(units|vtk|lattice|psc|validation|analysis|python)\\."

# The lattice in slabs over MPI ranks (-DYADELBM_MPI=ON), in its own build folder: the core's C++
# tests, the slab tests under mpirun with 1 to 4 ranks (mpi.slab_np*, tests/test_slab.cpp) and
# yadelbm.slab from Python with 2 and 3 (mpi.python_np*, tests/python_mpi/test_slab.py).
MPI_BUILD ?= build-mpi
mpi: deps
	cmake -S . -B $(MPI_BUILD) -DCMAKE_BUILD_TYPE=Release -DYADELBM_MPI=ON -DPython3_EXECUTABLE=$(PY) \
	  $(EXTRA_CMAKE_FLAGS)
	cmake --build $(MPI_BUILD) -j$(JOBS)
	cd $(MPI_BUILD) && ctest --output-on-failure -j1 -R "^(lattice|mpi)\\."

clean:
	rm -rf $(BUILD) $(SAN_BUILD) $(NOOMP_BUILD) $(MPI_BUILD) out
