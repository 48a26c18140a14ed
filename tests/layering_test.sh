#!/usr/bin/env bash
# The folders of core/src are the architecture: a module sees the headers of the modules it
# may use and no others. Compiles one-line probes with a module's own include path (as its
# target has it) and checks which includes resolve.
# The public headers are one folder (core/include/vantage), which every module's include path
# holds: what a module may not use of them is checked on its sources' includes.
#   layering_test.sh CXX "<include dirs of vantage_core_knowledge>" "<include dirs of vantage_core_world>"
#                        "<include dirs of vantage_core_host>" CORE_DIR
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
# Host facilities use the engine's public API alone.
probe host "$4" vantage/engine.hpp ok
probe host "$4" knowledge/knowledge_base.hpp refused
probe host "$4" world/scene.hpp refused
# The knowledge base consumes an update stream: it never sees the engine, nor a host facility.
core=$5
refuse_includes() {  # refuse_includes FOLDER PATTERN WHY
  if hits=$(grep -rnE "^#include \"($2)" "$core/src/$1"); then
    echo "FAIL: core/src/$1 includes $3:"; echo "$hits"; exit 1
  fi
  echo "ok: core/src/$1 includes no $3"
}
refuse_includes knowledge 'vantage/engine.hpp|vantage/host/|vantage/scenario.hpp|vantage/diagnostics.hpp' "engine or host header"
refuse_includes world 'vantage/engine.hpp|vantage/host/|vantage/diagnostics.hpp' "engine or host header"
refuse_includes queries 'vantage/engine.hpp|vantage/host/|vantage/diagnostics.hpp' "engine or host header"
refuse_includes scheduling 'vantage/engine.hpp|vantage/host/|vantage/diagnostics.hpp' "engine or host header"
refuse_includes config 'vantage/engine.hpp|vantage/host/|vantage/rdf.hpp' "engine, host or RDF header"
# The public headers: the embedding API never includes a host facility.
if hits=$(grep -lE '^#include "vantage/host/' "$core"/include/vantage/*.hpp); then
  echo "FAIL: embedding headers include host facilities: $hits"; exit 1
fi
echo "ok: core/include/vantage/*.hpp include no host facility"
