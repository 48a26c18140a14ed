#!/usr/bin/env bash
# Installs this build into a scratch prefix, builds examples/graspable_plugin against the
# installed SDK with find_package(vantage), runs its unit tests, and loads the plugin with
# the installed `vantage`; then installs the default component alone (engine, CLI, plugins,
# SDK: what a build of the CLI and plugins has, no bench, no test harness), builds the
# embedding example of docs/embedding.md against it and runs it with no environment at all:
# it must find the installed plugins by itself.
set -euo pipefail
build=$1
root=$2
embedding_source=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
cmake -S "$root/examples/graspable_plugin" -B "$work/build" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/build" >/dev/null
ctest --test-dir "$work/build" --output-on-failure
listing=$("$work/prefix/bin/vantage" --plugin-path "$work/build" plugins)
printf '%s\n' "$listing"
printf '%s\n' "$listing" | grep -q "^  isGraspable 0.2.0 " || { echo "the installed host did not load the plugin"; exit 1; }
printf '%s\n' "$listing" | grep -q "^  isOn 1.0.0 " || { echo "the installed host did not find its own plugins"; exit 1; }
echo "out-of-tree plugin: built, tested and loaded"

cmake --install "$build" --prefix "$work/minimal" --component Unspecified >/dev/null
[[ -x "$work/minimal/bin/vantage" ]] || { echo "the default component has no vantage"; exit 1; }
[[ ! -e "$work/minimal/bin/vantage-bench" ]] || { echo "the bench is in the default component"; exit 1; }
ls "$work/minimal/lib/vantage/plugins/"*.so >/dev/null || { echo "the default component has no plugins"; exit 1; }
! ls "$work/minimal/lib/"*vantage_testing* >/dev/null 2>&1 || { echo "the test harness is in the default component"; exit 1; }

mkdir -p "$work/embed"
cp "$embedding_source" "$work/embed/main.cpp"
cat > "$work/embed/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.16)
project(embedding_example CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(vantage REQUIRED)
add_executable(embedding_example main.cpp)
target_link_libraries(embedding_example PRIVATE vantage::core)
CMAKE
cmake -S "$work/embed" -B "$work/embed/build" -G Ninja -DCMAKE_PREFIX_PATH="$work/minimal" >/dev/null
cmake --build "$work/embed/build" >/dev/null
output=$(env -i "$work/embed/build/embedding_example" 2>&1) || { printf '%s\n' "$output"; echo "the embedding example failed"; exit 1; }
printf '%s\n' "$output"
printf '%s\n' "$output" | grep -q "CUP isOn TABLE" || { echo "the embedding example computed no facts against the installed package"; exit 1; }
echo "embedding example: built against the default component alone, found its plugins with no environment"
