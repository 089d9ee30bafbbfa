# Build of the AMPL-interfaced Ipopt driver.  `bash setup.sh` runs this; by hand:
#   make -j2                      -> bin/ipopt, bin/nlcheck, bin/ldltcheck and bin/kktfactor
#   make sanitize                 -> build-san/nlcheck and build-san/ipopt with ASan + UBSan (clang++)
#   make fuzz                     -> build-fuzz/fuzz_reader (libFuzzer, clang++)
CXX      ?= g++
OPT      ?= -O3
CXXFLAGS ?= $(OPT) -g -std=c++17 -Wall -Wextra -Wno-unused-parameter
IPOPT_INC ?= /usr/include/coin
LDLIBS   ?= -lipopt -lamd -lcxsparse -lldl -lmetis -lblas -ldl

CORE = src/nl_reader.cpp src/expr.cpp
DRV  = src/kkt_dump.cpp src/factor_stats.cpp src/ssids_api.cpp src/spral_abi.cpp src/tnlp.cpp src/sol_writer.cpp src/options.cpp src/suffix.cpp src/watchdog.cpp src/ldlt.cpp src/supernodal.cpp src/blas_threads.cpp src/ma27_abi.cpp src/console.cpp src/main.cpp
HDRS = $(wildcard src/*.hpp)

all: bin/ipopt bin/nlcheck bin/ldltcheck bin/kktfactor

build/%.o: src/%.cpp $(HDRS)
	@mkdir -p build
	$(CXX) $(CXXFLAGS) -pthread -I$(IPOPT_INC) -DHAVE_CSTDDEF -I/usr/include/mumps_seq -c $< -o $@

bin/ipopt: $(patsubst src/%.cpp,build/%.o,$(CORE) $(DRV))
	@mkdir -p bin
	$(CXX) $(CXXFLAGS) -pthread -o $@ $^ $(LDLIBS)

bin/ldltcheck: build/ldlt.o build/supernodal.o build/blas_threads.o build/ldltcheck.o
	@mkdir -p bin
	$(CXX) $(CXXFLAGS) -pthread -o $@ $^ -lamd -lcxsparse -lldl -lmetis -lblas -ldl

# factorizes KKT dumps offline with ldlt, MUMPS, SPRAL or PARDISO (the last two opened at run time)
bin/kktfactor: build/ldlt.o build/supernodal.o build/blas_threads.o build/kkt_dump.o build/ssids_api.o build/kktfactor.o
	@mkdir -p bin
	$(CXX) $(CXXFLAGS) -pthread -o $@ $^ -ldmumps_seq -lamd -lcxsparse -lldl -lmetis -lblas -ldl

bin/nlcheck: $(patsubst src/%.cpp,build/%.o,$(CORE) src/nlcheck.cpp)
	@mkdir -p bin
	$(CXX) $(CXXFLAGS) -o $@ $^

SANFLAGS = -O1 -g -std=c++17 -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer
sanitize: build-san/nlcheck build-san/ipopt
build-san/nlcheck: $(CORE) src/nlcheck.cpp $(HDRS)
	@mkdir -p build-san
	clang++ $(SANFLAGS) -o $@ $(CORE) src/nlcheck.cpp
# the whole driver (Ipopt itself is not instrumented)
build-san/ipopt: $(CORE) $(DRV) $(HDRS)
	@mkdir -p build-san
	clang++ $(SANFLAGS) -pthread -I$(IPOPT_INC) -DHAVE_CSTDDEF -o $@ $(CORE) $(DRV) $(LDLIBS)

fuzz: build-fuzz/fuzz_reader
build-fuzz/fuzz_reader: $(CORE) fuzz/fuzz_reader.cpp $(HDRS)
	@mkdir -p build-fuzz
	clang++ -O1 -g -std=c++17 -fsanitize=fuzzer,address,undefined -Isrc -o $@ $(CORE) fuzz/fuzz_reader.cpp

clean:
	rm -rf build build-san build-fuzz bin

.PHONY: all sanitize fuzz clean
