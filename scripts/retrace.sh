#!/usr/bin/env bash
# One entry point for a fresh Debian 12 machine:
#   scripts/retrace.sh demo   install what is missing, build, run the main job
#                             (a simulated teach-and-repeat flight)
#   scripts/retrace.sh test   install what is missing, check the layout
#                             (.clang-format), build, run every test
#                             (Release with warnings as errors, then again
#                             under AddressSanitizer + UBSan, then the route
#                             reader under libFuzzer for a bounded time);
#                             the ROS tests (ctest names "ros.*") run in the
#                             Release pass, against a private rosmaster, and
#                             so do the real-time two-process flights
#                             ("live.*": a sanitizer's slowdown is no vehicle's)
#   scripts/retrace.sh format lay out every C++ file as .clang-format says
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$here"
jobs="$(nproc 2>/dev/null || echo 2)"

packages=(
  build-essential cmake ninja-build pkg-config
  libopencv-dev libhwy-dev libcli11-dev libfmt-dev nlohmann-json3-dev libturbojpeg0-dev
  libgtest-dev libbenchmark-dev libsqlite3-dev libxxhash-dev
  libavcodec-dev libavformat-dev libavutil-dev  # H.264 over RTP: the simulated vehicle's video
  clang       # libFuzzer for the route-reader fuzz target
  clang-format  # the layout check (.clang-format)
  libegl-dev libgl-dev libopengl-dev libegl-mesa0 libgl1-mesa-dri  # headless OpenGL (llvmpipe) for the simulator
  opencv-doc  # standard test images: graf1/graf3 + H1to3p.xml, leuvenA/B
  ros-core-dev libcv-bridge-dev libimage-transport-dev python3-roslaunch  # ROS 1: retrace_node, bags, rosmaster
)

install_missing() {
  local missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "retrace: installing ${missing[*]}"
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "retrace: need root or sudo to install ${missing[*]}" >&2; exit 1; }
    sudo="sudo"
  fi
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# Every C++ file as .clang-format lays it out; the check runs first in
# `test` so a layout slip fails in seconds, not after the builds.
cpp_files() { git ls-files '*.cc' '*.h'; }
check_format() {
  cpp_files | xargs clang-format --dry-run --Werror || {
    echo "retrace: these files are not laid out as .clang-format says; run scripts/retrace.sh format" >&2
    return 1
  }
}

build() {  # build DIR [cmake args...]
  local dir="$1"; shift
  cmake -S . -B "$dir" -G Ninja "$@" >/dev/null
  cmake --build "$dir" -j "$jobs"
}

# Builds the route-reader fuzz target with clang and runs it for $1 seconds,
# seeded with a real route taught from two opencv-doc images.
fuzz_route_reader() {
  local seconds="$1" corpus=build/fuzz/corpus samples=/usr/share/doc/opencv-doc/examples/data
  CXX=clang++ build build/fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DRETRACE_FUZZ=ON -DRETRACE_BUILD_TESTS=OFF -DRETRACE_BUILD_APPS=OFF -DRETRACE_BUILD_BENCHMARKS=OFF -DRETRACE_ROS=OFF
  mkdir -p "$corpus" build/fuzz/seed
  printf 'image,timestamp,heading_deg,altitude_m\nleuvenA.jpg,0,90,1.5\nleuvenB.jpg,1,91,1.6\n' \
    > build/fuzz/seed/telemetry.csv
  rm -f build/fuzz/seed/seed.route
  ./build/release/apps/retrace teach --images "$samples" --telemetry build/fuzz/seed/telemetry.csv \
    --out build/fuzz/seed/seed.route --every-n 1 >/dev/null
  { printf '\x00'; cat build/fuzz/seed/seed.route; } > "$corpus/seed-route"
  # Image headers (selector 4): a JPEG and a PNG.
  { printf '\x04'; cat "$samples/LinuxLogo.jpg"; } > "$corpus/seed-jpeg"
  { printf '\x04'; cat "$samples/templ.png"; } > "$corpus/seed-png"
  # Telemetry CSV (selector 6).
  { printf '\x06'; cat build/fuzz/seed/telemetry.csv; } > "$corpus/seed-telemetry"
  ASAN_OPTIONS=detect_leaks=1 ./build/fuzz/fuzz/route_reader_fuzz -max_total_time="$seconds" -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 "$corpus"
  # The MAVLink parser, seeded with the golden frames (../shared/mavlink)
  # when they are there: a third of the route reader's time.
  local mavlink_corpus=build/fuzz/mavlink-corpus
  mkdir -p "$mavlink_corpus"
  if [ -f ../shared/mavlink/vectors.json ]; then
    local hex
    hex="$(grep -o '"hex": "[0-9a-f]*"' ../shared/mavlink/vectors.json | cut -d'"' -f4 | tr -d '\n')"
    # shellcheck disable=SC2059  # the format is the frames' bytes as \xHH escapes
    printf "\\x07$(sed 's/../\\x&/g' <<< "$hex")" > "$mavlink_corpus/seed-vectors"
  fi
  ASAN_OPTIONS=detect_leaks=1 ./build/fuzz/fuzz/mavlink_parser_fuzz -max_total_time="$(( seconds / 3 + 1 ))" \
    -timeout=10 -rss_limit_mb=1024 -print_final_stats=1 "$mavlink_corpus"
}

case "${1:-}" in
  demo)
    install_missing
    build build/release -DCMAKE_BUILD_TYPE=Release
    # The simulator: teach a route in a rendered mountain valley, repeat it
    # with the engine in the loop, and write a report.
    ./build/release/apps/retrace sim demo --out out/sim
    echo "retrace: open out/sim/nominal/index.html for the report"
    ;;
  test)
    install_missing
    check_format
    build build/release -DCMAKE_BUILD_TYPE=Release -DRETRACE_WERROR=ON
    ctest --test-dir build/release --output-on-failure -j "$jobs"
    # Sanitizers: no benchmarks needed there, and -O1 keeps it quick. The
    # ROS adapter is left out: ROS's own libraries are not instrumented, and
    # its real-time loop test measures a 20 Hz flight the sanitizers slow.
    build build/asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
      -DRETRACE_WERROR=ON -DRETRACE_SANITIZE=ON -DRETRACE_BUILD_BENCHMARKS=OFF -DRETRACE_ROS=OFF
    # Mesa's llvmpipe keeps some allocations for the life of the process;
    # the suppressions name only its libraries, never retrace's.
    ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      LSAN_OPTIONS=suppressions="$here/cmake/lsan_suppressions.txt" \
      ctest --test-dir build/asan --output-on-failure -j "$jobs" -E '^(Sim|live\.)'
    # The simulator's tests (suites Sim*): llvmpipe leaks 112 bytes from
    # JIT-compiled code that LeakSanitizer cannot attribute to any library,
    # so no suppression matches; every other sanitizer check stays on.
    ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      ctest --test-dir build/asan --output-on-failure -j "$jobs" -R '^Sim'

    fuzz_route_reader "${RETRACE_FUZZ_SECONDS:-60}"
    ;;
  format)
    cpp_files | xargs clang-format -i
    ;;
  *)
    echo "usage: scripts/retrace.sh demo|test|format" >&2
    exit 2
    ;;
esac
