#!/usr/bin/env bash
# Build BLASFEO (and optionally HPIPM) for this CPU, ABI-compatible with the casadi wheel's
# hpipm plugin, into PREFIX (PREFIX/lib/libblasfeo.so.0, PREFIX/lib/libhpipm.so).
#
# The casadi 3.8.2 wheel ships BLASFEO built with TARGET=GENERIC (portable C kernels, no AVX)
# and HPIPM with TARGET=AVX. Its hpipm plugin (libcasadi_conic_hpipm.so) and libhpipm.so find
# libblasfeo.so.0 through RUNPATH $ORIGIN, which LD_LIBRARY_PATH precedes, so a process started
# with LD_LIBRARY_PATH=PREFIX/lib uses the library built here. Nothing in the installed casadi
# package is changed. Opt-in: see `python benchmarks/bench_qp_floor.py --blasfeo PREFIX`.
#
# Versions: the commits casadi's CMakeLists.txt pins (BUILD_BLASFEO_VERSION, BUILD_HPIPM_VERSION),
# with casadi's blasfeo_alloc_guard.patch and casadi's flags (Release, -std=c99
# -Wno-implicit-function-declaration -Wno-incompatible-pointer-types, shared), EXT_DEP on (the
# wheel's library exports the EXT_DEP print functions) and LA=HIGH_PERFORMANCE (the wheel's:
# panel-major lib4). TARGET=GENERIC, X64_INTEL_HASWELL and X64_INTEL_SANDY_BRIDGE all use a
# panel size of 4 (D_PS 4, D_PLD 4, 64-byte cache line), so the matrices' memory layout and
# sizes, which hpipm computes through BLASFEO's own functions and macros, are the same.
# Measured on the EXP1 CA-MPC QPs (bench_qp_floor --blasfeo, 184 problems): HASWELL and
# SANDY_BRIDGE give the wheel's solutions up to rounding (the same statuses); X64_AMD_BULLDOZER
# (also panel size 4) gave other solutions (26 of 184 statuses differ, |dw| median 1.6) and is
# refused; X64_INTEL_SKYLAKE_X (panel size 8) is not layout-compatible.
#
# Usage:
#   scripts/build_blasfeo.sh PREFIX [--target X64_INTEL_HASWELL] [--hpipm] [--jobs 2]
#       [--blasfeo-src GIT_URL_OR_DIR] [--hpipm-src GIT_URL_OR_DIR] [--work DIR]
#   --target      BLASFEO TARGET (X64_INTEL_HASWELL: AVX2 + FMA, also AMD Zen; X64_INTEL_SANDY_BRIDGE:
#                 AVX; GENERIC: the wheel's, as a control)
#   --hpipm       also build HPIPM (TARGET=AVX, as the wheel's) against this BLASFEO
#   --*-src       a git URL or a local clone / mirror (default: github)
#   --work        where the sources and build trees go (default PREFIX/.build)
set -euo pipefail

BLASFEO_COMMIT=fb39d77a8c2d87805d38d41635a1402b5bcb9e18 # casadi: BUILD_BLASFEO_VERSION (0.1.4.2)
HPIPM_COMMIT=5aac723660da0e1c9c47a9b98a0a80c5789aaed4   # casadi: BUILD_HPIPM_VERSION

die() { echo "build_blasfeo.sh: $*" >&2; exit 2; }

[ $# -ge 1 ] || die "usage: $0 PREFIX [--target T] [--hpipm] [--jobs N] [--blasfeo-src S] [--hpipm-src S] [--work DIR]"
PREFIX=$1
shift
TARGET=X64_INTEL_HASWELL
WITH_HPIPM=0
JOBS=2
BLASFEO_SRC=https://github.com/giaf/blasfeo.git
HPIPM_SRC=https://github.com/giaf/hpipm.git
WORK=
while [ $# -gt 0 ]; do
    case $1 in
    --target) TARGET=$2; shift 2 ;;
    --hpipm) WITH_HPIPM=1; shift ;;
    --jobs) JOBS=$2; shift 2 ;;
    --blasfeo-src) BLASFEO_SRC=$2; shift 2 ;;
    --hpipm-src) HPIPM_SRC=$2; shift 2 ;;
    --work) WORK=$2; shift 2 ;;
    *) die "unknown argument $1" ;;
    esac
done
case $TARGET in
X64_INTEL_HASWELL) FLAGS_NEEDED="avx2 fma" ;;
X64_INTEL_SANDY_BRIDGE) FLAGS_NEEDED="avx" ;;
GENERIC) FLAGS_NEEDED="" ;;
X64_AMD_BULLDOZER) die "--target X64_AMD_BULLDOZER gave wrong hpipm solutions on the EXP1 QPs (see the header)" ;;
*) die "unsupported --target $TARGET (X64_INTEL_HASWELL, X64_INTEL_SANDY_BRIDGE, GENERIC)" ;;
esac
for f in $FLAGS_NEEDED; do
    grep -q -w "$f" /proc/cpuinfo || die "this CPU lacks $f, needed by TARGET=$TARGET"
done
for tool in git cmake make gcc; do
    command -v $tool >/dev/null || die "$tool not found"
done

mkdir -p "$PREFIX"
PREFIX=$(cd "$PREFIX" && pwd)
WORK=${WORK:-$PREFIX/.build}
mkdir -p "$WORK"
WORK=$(cd "$WORK" && pwd)

checkout() { # name source commit
    local dir=$WORK/src/$1
    if [ ! -d "$dir/.git" ]; then
        rm -rf "$dir"
        git clone -q "$2" "$dir"
    fi
    git -C "$dir" checkout -q -f "$3"
    git -C "$dir" clean -q -f -d
    echo "$dir"
}

# casadi's cmake/blasfeo_alloc_guard.patch (over-allocate blasfeo_allocate_* by one block)
ALLOC_GUARD_PATCH=$(cat <<'EOF'
diff --git a/auxiliary/x_aux_ext_dep.c b/auxiliary/x_aux_ext_dep.c
--- a/auxiliary/x_aux_ext_dep.c
+++ b/auxiliary/x_aux_ext_dep.c
@@ -39,7 +39,7 @@
 // create a matrix structure for a matrix of size m*n by dynamically allocating the memory
 void ALLOCATE_MAT(int m, int n, struct MAT *sA)
 	{
-	size_t size = MEMSIZE_MAT(m, n);
+	size_t size = MEMSIZE_MAT(m, n) + 64;
 	void *mem;
 	blasfeo_malloc_align(&mem, size);
 	blasfeo_zero_memset(size, mem);
@@ -65,7 +65,7 @@ void FREE_MAT(struct MAT *sA)
 // create a vector structure for a vector of size m by dynamically allocating the memory
 void ALLOCATE_VEC(int m, struct VEC *sa)
 	{
-	size_t size = MEMSIZE_VEC(m);
+	size_t size = MEMSIZE_VEC(m) + 64;
 	void *mem;
 	blasfeo_malloc_align(&mem, size);
 	blasfeo_zero_memset(size, mem);
EOF
)

CFLAGS_CASADI="-std=c99 -Wno-implicit-function-declaration -Wno-incompatible-pointer-types"

src=$(checkout blasfeo "$BLASFEO_SRC" "$BLASFEO_COMMIT")
echo "$ALLOC_GUARD_PATCH" | git -C "$src" apply --ignore-whitespace -
build=$WORK/build-blasfeo-$TARGET
rm -rf "$build"
mkdir -p "$build"
echo "BLASFEO $BLASFEO_COMMIT ($(cat "$src/version")), TARGET=$TARGET LA=HIGH_PERFORMANCE -> $PREFIX"
cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=Release "-DCMAKE_C_FLAGS=$CFLAGS_CASADI" \
    -DEXT_DEP=ON -DTARGET="$TARGET" -DLA=HIGH_PERFORMANCE -DBUILD_SHARED_LIBS=ON \
    -DBLASFEO_TESTING=OFF -DBLASFEO_EXAMPLES=OFF -DCMAKE_INSTALL_PREFIX="$PREFIX" \
    -DCMAKE_INSTALL_LIBDIR=lib >"$build/cmake.log" 2>&1 || { tail -20 "$build/cmake.log"; die "cmake failed (BLASFEO)"; }
make -C "$build" -j"$JOBS" >"$build/make.log" 2>&1 || { tail -20 "$build/make.log"; die "make failed (BLASFEO)"; }
make -C "$build" install >"$build/install.log" 2>&1 || die "make install failed (BLASFEO)"
[ -e "$PREFIX/lib/libblasfeo.so.0" ] || die "no $PREFIX/lib/libblasfeo.so.0 after the install"

if [ "$WITH_HPIPM" = 1 ]; then
    hsrc=$(checkout hpipm "$HPIPM_SRC" "$HPIPM_COMMIT")
    hbuild=$WORK/build-hpipm
    rm -rf "$hbuild"
    mkdir -p "$hbuild"
    echo "HPIPM $HPIPM_COMMIT, TARGET=AVX, against $PREFIX -> $PREFIX"
    # casadi's options (MARCH_NATIVE off, no tests); its RUNPATH $ORIGIN like the wheel's
    cmake -S "$hsrc" -B "$hbuild" -DCMAKE_BUILD_TYPE=Release -DTARGET=AVX -DMARCH_NATIVE=OFF \
        -DHPIPM_TESTING=OFF -DBUILD_SHARED_LIBS=ON -DBLASFEO_PATH="$PREFIX" \
        '-DCMAKE_INSTALL_RPATH=$ORIGIN' -DCMAKE_INSTALL_PREFIX="$PREFIX" \
        >"$hbuild/cmake.log" 2>&1 || { tail -20 "$hbuild/cmake.log"; die "cmake failed (HPIPM)"; }
    make -C "$hbuild" -j"$JOBS" >"$hbuild/make.log" 2>&1 || { tail -20 "$hbuild/make.log"; die "make failed (HPIPM)"; }
    make -C "$hbuild" install >"$hbuild/install.log" 2>&1 || die "make install failed (HPIPM)"
    [ -e "$PREFIX/lib/libhpipm.so" ] || die "no $PREFIX/lib/libhpipm.so after the install"
fi

cat >"$PREFIX/BUILD_INFO" <<EOF
blasfeo_commit=$BLASFEO_COMMIT
blasfeo_target=$TARGET
blasfeo_la=HIGH_PERFORMANCE
hpipm_commit=$([ "$WITH_HPIPM" = 1 ] && echo "$HPIPM_COMMIT" || echo none)
cflags=$CFLAGS_CASADI
gcc=$(gcc -dumpfullversion)
EOF
echo "done: LD_LIBRARY_PATH=$PREFIX/lib makes casadi's hpipm plugin use it"
echo "check its kernels first: python scripts/check_blasfeo.py $PREFIX"
