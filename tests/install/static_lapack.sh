#!/bin/sh
# tests/install/static_lapack.sh — with RI_STATIC_LAPACK (the default), the programs carry
# LAPACKE/LAPACK/BLAS and the Fortran runtime themselves (core/CMakeLists.txt): none of
# their DT_NEEDED entries is liblapacke, liblapack, libblas or libgfortran. Fails too when
# the build found no static archives (STATIC = OFF: libgfortran-12-dev or liblapacke-dev
# missing, which scripts/setup-deps.sh installs).
#   sh static_lapack.sh STATIC BINARY...
set -eu
static=$1
shift
if [ "$static" != ON ]; then
    echo "static_lapack: the build links the shared LAPACK (no static archives found at configure)"
    exit 1
fi
bad=0
for bin in "$@"; do
    libs=$(readelf -d "$bin" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p' | tr '\n' ' ')
    case " $libs" in
    *" liblapack"* | *" libblas"* | *" libgfortran"* | *" libquadmath"*)
        echo "static_lapack: $(basename "$bin") needs a shared LAPACK/BLAS/Fortran library: $libs"
        bad=1
        ;;
    *) echo "ok: $(basename "$bin") needs $libs" ;;
    esac
done
exit $bad
