#!/usr/bin/env bash
# The folders of core/src are the architecture: a module sees the headers of the modules it
# may use and no others. Compiles one-line probes with a module's own include path (as its
# target has it) and checks which includes resolve.
#   layering_test.sh CXX "<include dirs of vantage_core_knowledge>" "<include dirs of vantage_core_world>"
set -euo pipefail
cxx=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
flags() { local out=""; IFS=';' read -ra dirs <<< "$1"; for d in "${dirs[@]}"; do out+=" -I$d"; done; echo "$out"; }
probe() {  # probe NAME "INCLUDE DIRS" HEADER expect(ok|refused)
  printf '#include "%s"\n' "$3" > "$work/$1.cpp"
  if $cxx -std=c++20 -fsyntax-only $(flags "$2") "$work/$1.cpp" 2> "$work/$1.log"; then got=ok; else got=refused; fi
  if [[ $got != "$4" ]]; then echo "FAIL: $1 including $3: $got, expected $4"; grep -m3 "error" "$work/$1.log"; exit 1; fi
  echo "ok: $1 including $3: $got"
}
probe knowledge "$2" scheduling/changes.hpp ok
probe knowledge "$2" knowledge/knowledge_base.hpp ok
probe knowledge "$2" scheduling/scheduler.hpp refused
probe knowledge "$2" queries/geometry.hpp refused
probe world "$3" world/scene.hpp ok
probe world "$3" queries/geometry.hpp refused
probe world "$3" knowledge/knowledge_base.hpp refused
