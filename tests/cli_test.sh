#!/usr/bin/env bash
# The vantage command line as a user runs it: exit codes, output formats, error messages.
set -u
vantage=$1
root=$2
data=$root/tests/data
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# run --format jsonl: one JSON object per line, with the contract's fields.
out=$("$vantage" run "$root/examples/tabletop.yaml" --format jsonl --verify 2>/tmp/vantage_cli_err.$$)
code=$?
[[ $code -eq 0 ]] || fail "run jsonl exited $code: $(cat /tmp/vantage_cli_err.$$)"
[[ $(cat /tmp/vantage_cli_err.$$) == "vantage: verified 6 step(s): after each, incremental evaluation equals a full recomputation" ]] \
  || fail "run --verify did not say what it checked, or said more: $(cat /tmp/vantage_cli_err.$$)"
lines=$(printf '%s\n' "$out" | grep -c .)
[[ $lines -gt 20 ]] || fail "run jsonl printed only $lines lines"
if ! printf '%s\n' "$out" | python3 -c '
import json, sys
required = {"t", "step", "op", "model", "subject", "predicate", "object", "inferred"}
for n, line in enumerate(sys.stdin, 1):
    fact = json.loads(line)
    missing = required - fact.keys()
    assert not missing, f"line {n}: missing {missing}"
    assert fact["op"] in ("add", "remove"), "line %d: bad op" % n
    assert isinstance(fact["inferred"], bool)
'; then fail "run jsonl output does not follow the contract"; fi
printf '%s\n' "$out" | grep -q '"step":"stack","op":"add","model":"JIDO","subject":"CUP","predicate":"isOn","object":"BOOK","inferred":false' \
  || fail "run jsonl lacks CUP isOn BOOK at step stack"

# Every example replays, and its incremental evaluation agrees with recomputation at each step.
for example in "$root"/examples/*.yaml; do
  "$vantage" run "$example" --format jsonl --verify >/dev/null 2>/tmp/vantage_cli_err.$$ \
    || fail "$(basename "$example") did not replay cleanly: $(cat /tmp/vantage_cli_err.$$)"
done

# run --format text: grouped by step.
text=$("$vantage" run "$root/examples/tabletop.yaml")
printf '%s\n' "$text" | grep -q '^step stack (t=1)$' || fail "text output has no 'step stack' heading"
printf '%s\n' "$text" | grep -q '^  + \[JIDO\] CRATE contains TOY   (inferred by contains)$' || fail "text output lacks the inferred contains"

# check: valid scenario.
"$vantage" check "$root/examples/tabletop.yaml" | grep -q ': ok (2 agents, 5 objects, 6 steps, 8 relations)' \
  || fail "check of the example did not say ok"

# plugins: each relation with its cost, trigger and parameters; options after the subcommand
# as before it; booleans as true/false.
plugins=$("$vantage" plugins)
after=$("$vantage" plugins --plugin-path "$root/build-does-not-exist" 2>&1)
[[ $after == *"$root/build-does-not-exist"* ]] || fail "plugins --plugin-path after the subcommand was not taken: $after"
printf '%s\n' "$plugins" | grep -q "furniture = false .*(default false)" || fail "a boolean parameter does not print as false"
printf '%s\n' "$plugins" | grep -A3 "^  isLocatedAt" | grep -q "reads: each agent's belief$" || fail "isLocatedAt does not say it reads beliefs"
printf '%s\n' "$plugins" | grep -A3 "^  sees" | grep -q "reads: the scene (auto)" || fail "sees does not say it reads the scene"
for r in isOn isIn isNextTo isLocatedAt; do
  printf '%s\n' "$plugins" | grep -q "^  $r 1.0.0 .*cost cheap, trigger on_change" || fail "plugins does not list $r"
done
printf '%s\n' "$plugins" | grep -q "^  reachable 2.0.0 .*cost expensive, trigger on_demand" || fail "plugins does not list reachable"
for r in sees looksAt; do
  printf '%s\n' "$plugins" | grep -q "^  $r 1.0.0 .*cost moderate, trigger on_change" || fail "plugins does not list $r"
done
printf '%s\n' "$plugins" | grep -q "^  pointsAt 1.1.0 .*cost moderate, trigger on_change" || fail "plugins does not list pointsAt"
printf '%s\n' "$plugins" | grep -q 'contact_tolerance = 0.03 m' || fail "plugins does not list parameters"
bad_plugins=$("$vantage" --plugin-path "$root/tests/data" plugins)
printf '%s\n' "$bad_plugins" | grep -q "^  isOn" || fail "plugins with an extra path lost the real ones"

# Bad input: exit code 2, the file and line on stderr, nothing on stdout, no crash.
for case in "unknown_key.yaml:5:unknown key 'colour'" "unknown_id.yaml:10:no entity 'GHOST' in the scene" \
            "nan_pose.yaml:5:is not a finite number" "missing_mesh.yaml:7:mesh file not found" \
            "malformed.yaml:5:malformed YAML" "unknown_relation.yaml:5:unknown relation 'isOnTop'" \
            "unknown_parameter.yaml:6:has no parameter 'tolerence'"; do
  file=${case%%:*}; rest=${case#*:}; line=${rest%%:*}; message=${rest#*:}
  for cmd in run check; do
    stdout=$("$vantage" $cmd "$data/bad/$file" 2>/tmp/vantage_cli_err.$$)
    code=$?
    err=$(cat /tmp/vantage_cli_err.$$)
    [[ $code -eq 2 ]] || fail "$cmd $file exited $code, expected 2"
    [[ $err == *"$data/bad/$file:$line: "*"$message"* ]] || fail "$cmd $file: stderr '$err' lacks '$file:$line: ... $message'"
    [[ -z $stdout ]] || fail "$cmd $file printed on stdout: $stdout"
  done
done
# check reads what run reads before its first step (imports, URDFs, meshes, the plugins'
# settings): a bad import fails both, naming the imported file and its line.
for cmd in run check; do
  stdout=$("$vantage" $cmd "$data/bad/bad_import.yaml" 2>/tmp/vantage_cli_err.$$)
  code=$?
  err=$(cat /tmp/vantage_cli_err.$$)
  [[ $code -eq 2 ]] || fail "$cmd bad_import.yaml exited $code, expected 2"
  [[ $err == *"$data/bad/bad_import.nq:2: not an N-Quads statement"* ]] || fail "$cmd bad_import.yaml: stderr '$err' does not name bad_import.nq and its line 2"
  [[ -z $stdout ]] || fail "$cmd bad_import.yaml printed on stdout: $stdout"
done
"$vantage" run "$data/no_such_file.yaml" 2>/dev/null; [[ $? -eq 2 ]] || fail "a missing scenario did not exit 2"
"$vantage" run "$root/examples/tabletop.yaml" --format xml >/dev/null 2>&1 && fail "--format xml was accepted"

# query: a pattern after a step, with variables and joins; history with --time.
tmp=$(mktemp -d)
out=$("$vantage" query "$root/examples/tabletop.yaml" --at stack '?x isOn BOOK' --model JIDO)
[[ $? -eq 0 && $out == "[JIDO] ?x=CUP"* ]] || fail "query ?x isOn BOOK at stack: '$out'"
out=$("$vantage" query "$root/examples/tabletop.yaml" --at 3 '?x isIn ?c, ?c isOn TABLE' --format jsonl)
# Only Jido perceived the toy: it appeared inside the closed crate, out of Achile's sight.
[[ $(printf '%s\n' "$out" | grep -c '"bindings":{"c":"CRATE","x":"TOY"}') -eq 1 && $out == *'"model":"JIDO"'* ]] ||
  fail "query join in jsonl: '$out'"
out=$("$vantage" divergences "$root/examples/tabletop.yaml" --at contain --agent ACHILE)
[[ $? -eq 0 && $out == *"ACHILE has not perceived TOY; it isIn CRATE"* ]] || fail "divergences at contain: '$out'"
out=$("$vantage" divergences "$root/examples/tabletop.yaml" --at contain --agent JIDO)
[[ $? -eq 0 && -z $out ]] || fail "a robot's belief is the scene, yet: '$out'"
"$vantage" divergences "$root/examples/tabletop.yaml" --at contain --agent NOBODY >/dev/null 2>&1 && fail "divergences of an unknown agent"
out=$("$vantage" query "$root/examples/tabletop.yaml" --at separate '?x isOn BOOK' --model JIDO --time 1.5)
[[ $out == "[JIDO] ?x=CUP"* ]] || fail "query --time 1.5 did not answer from history: '$out'"
out=$("$vantage" query "$root/examples/tabletop.yaml" --at separate '?x isOn BOOK' --model JIDO)
[[ $? -eq 1 && $out == "(no answer)" ]] || fail "a query without answer: exit and output '$out'"
"$vantage" query "$root/examples/tabletop.yaml" --at stack '?x isOn' 2>"$tmp/err" >/dev/null
[[ $? -eq 2 && $(cat "$tmp/err") == *"'?x isOn' is not a pattern of three terms"* ]] || fail "bad pattern: $(cat "$tmp/err")"
"$vantage" query "$root/examples/tabletop.yaml" --at nowhere '?x isOn BOOK' 2>"$tmp/err" >/dev/null
[[ $? -eq 2 && $(cat "$tmp/err") == *"--at nowhere: no step has that label or number (steps: initial, stack"* ]] \
  || fail "unknown step: $(cat "$tmp/err")"

# run --journal, then the journal; a second run resumes and prints nothing again.
"$vantage" run "$root/examples/tabletop.yaml" --journal "$tmp/j.db" --format jsonl > "$tmp/first" || fail "run --journal failed"
grep -q '"update":1,"seq":1,' "$tmp/first" || fail "journaled jsonl lacks update and seq"
"$vantage" journal "$tmp/j.db" | head -1 | grep -q "update(s), $(grep -c . "$tmp/first") change(s)" \
  || fail "journal does not list what the run printed: $("$vantage" journal "$tmp/j.db" | head -1)"
again=$("$vantage" run "$root/examples/tabletop.yaml" --journal "$tmp/j.db" --format jsonl 2>"$tmp/err")
[[ -z $again && $(cat "$tmp/err") == *"recovered"* && $(cat "$tmp/err") == *"already holds all "*" update(s) of this run"* ]] \
  || fail "resume printed '$again' / '$(cat "$tmp/err")'"
# The operator's way back: truncated after update 2, the journal keeps updates 1 and 2 as they
# were; the next run resumes after them and prints only what came after.
"$vantage" journal "$tmp/j.db" --truncate-after 2 | grep -q "removed [1-9][0-9]* update(s) after update 2" \
  || fail "journal --truncate-after did not report what it removed"
[[ $("$vantage" journal "$tmp/j.db" | head -1) == *": 2 update(s), "$(grep -c '"update":[12],' "$tmp/first")" change(s)"* ]] \
  || fail "the truncated journal does not hold updates 1 and 2 alone: $("$vantage" journal "$tmp/j.db" | head -1)"
"$vantage" run "$root/examples/tabletop.yaml" --journal "$tmp/j.db" --format jsonl > "$tmp/resumed" 2>"$tmp/err" \
  || fail "resuming a truncated journal failed: $(cat "$tmp/err")"
[[ $(grep -c . "$tmp/resumed") -eq $(grep -vc '"update":[12],' "$tmp/first") ]] && ! grep -q '"update":[12],' "$tmp/resumed" \
  || fail "after truncation, the run did not resume after update 2"
"$vantage" journal "$tmp/missing.db" --truncate-after 1 2>"$tmp/err"; [[ $? -eq 2 && $(cat "$tmp/err") == *"$tmp/missing.db"* ]] \
  || fail "truncating a missing journal: $(cat "$tmp/err")"
# The perception a run recorded, exported as a scenario: run again, the same facts at the same
# steps (the steps are labelled by update number: the labels differ, nothing else).
"$vantage" run "$root/examples/tabletop.yaml" --journal "$tmp/rec.db" --format jsonl > "$tmp/recorded" || fail "run --journal failed"
"$vantage" journal export-scenario "$tmp/rec.db" > "$tmp/export.yaml" 2>"$tmp/err" || fail "export-scenario failed: $(cat "$tmp/err")"
grep -q "^deployment: .*examples/deploy/tabletop.yaml" "$tmp/export.yaml" || fail "the export does not name the deployment"
"$vantage" run "$tmp/export.yaml" --format jsonl > "$tmp/replayed" 2>"$tmp/err" || fail "the export does not run: $(cat "$tmp/err")"
facts() { /usr/bin/python3 -c 'import json,sys
for l in open(sys.argv[1]): c=json.loads(l); print(c["t"], c["op"], c["model"], c["subject"], c["predicate"], c["object"])' "$1"; }
[[ -s $tmp/replayed ]] && diff <(facts "$tmp/recorded") <(facts "$tmp/replayed") > "$tmp/diff" \
  || fail "the exported scenario replays to other facts: $(head -5 "$tmp/diff")"
"$vantage" journal export-scenario "$tmp/missing.db" 2>"$tmp/err"; [[ $? -eq 2 && $(cat "$tmp/err") == *"$tmp/missing.db"*"no such journal"* ]] \
  || fail "exporting a missing journal: $(cat "$tmp/err")"
"$vantage" journal 2>"$tmp/err"; [[ $? -eq 2 && $(cat "$tmp/err") == *"give a JOURNAL"* ]] || fail "journal without a file: $(cat "$tmp/err")"
# A journal of another scenario is refused, naming the journal; --journal-reset starts anew.
sed 's/^name: .*/name: another-tabletop/; s/  - id: CUP$/  - id: MUG/' "$root/examples/tabletop.yaml" > "$tmp/other.yaml"
sed -i 's/\bCUP\b/MUG/g' "$tmp/other.yaml"
ln -sf "$root/examples/robots" "$tmp/robots"; ln -sf "$root/examples/meshes" "$tmp/meshes"
[[ -d "$root/examples/deploy" ]] && ln -sf "$root/examples/deploy" "$tmp/deploy"
"$vantage" run "$tmp/other.yaml" --journal "$tmp/j.db" >/dev/null 2>"$tmp/err"
[[ $? -eq 2 && $(cat "$tmp/err") == *"$tmp/j.db"*"written by another run"* ]] \
  || fail "a journal of another scenario was not refused: $(cat "$tmp/err")"
"$vantage" run "$tmp/other.yaml" --journal "$tmp/j.db" --journal-reset --format jsonl > "$tmp/reset" 2>"$tmp/err" \
  || fail "--journal-reset failed: $(cat "$tmp/err")"
grep -q '"subject":"MUG"' "$tmp/reset" && grep -q '"update":1,"seq":1,' "$tmp/reset" \
  || fail "--journal-reset did not start the journal anew"
# Committed but perhaps not printed (a kill -9 between the two): printed again, marked.
python3 -c 'import sqlite3, sys; c = sqlite3.connect(sys.argv[1]); c.execute("UPDATE meta SET value = 1 WHERE key = '"'"'delivered'"'"'"); c.commit()' "$tmp/j.db"
"$vantage" run "$tmp/other.yaml" --journal "$tmp/j.db" --format jsonl > "$tmp/replayed" 2>"$tmp/err" || fail "resume failed: $(cat "$tmp/err")"
[[ $(grep -c . "$tmp/replayed") -gt 0 && $(grep -c '"replayed":true' "$tmp/replayed") -eq $(grep -c . "$tmp/replayed") ]] \
  && ! grep -q '"update":1,' "$tmp/replayed" && [[ $(cat "$tmp/err") == *"printed again, marked replayed"* ]] \
  || fail "undelivered updates were not printed again: $(head -3 "$tmp/replayed") / $(cat "$tmp/err")"
# Inspection is read-only: an SQLite file of something else is refused and left as it was.
python3 -c 'import sqlite3, sys; c = sqlite3.connect(sys.argv[1]); c.execute("CREATE TABLE notes (t TEXT)"); c.commit()' "$tmp/app.db"
sum=$(md5sum < "$tmp/app.db")
"$vantage" journal "$tmp/app.db" 2>"$tmp/err"; [[ $? -eq 2 && $(cat "$tmp/err") == *"not a Vantage journal"* ]] \
  || fail "an application's database taken as a journal: $(cat "$tmp/err")"
[[ $(md5sum < "$tmp/app.db") == "$sum" && ! -e "$tmp/app.db-wal" ]] || fail "vantage journal wrote to a file it inspected"
echo "not a journal" > "$tmp/bad.db"
"$vantage" journal "$tmp/bad.db" 2>"$tmp/err"; [[ $? -eq 2 && $(cat "$tmp/err") == *"$tmp/bad.db"* ]] || fail "bad journal: $(cat "$tmp/err")"

# run --export: N-Quads of every model; Turtle needs a model, checked before running.
"$vantage" run "$root/examples/tabletop.yaml" --export "$tmp/m.nq" >/dev/null || fail "export .nq failed"
grep -q '<http://kb.openrobots.org#BOOK> <http://kb.openrobots.org#isOn> <http://kb.openrobots.org#TABLE> <http://kb.openrobots.org/models/ACHILE> .' "$tmp/m.nq" \
  || fail "the N-Quads export lacks BOOK isOn TABLE in ACHILE's graph"
out=$("$vantage" run "$root/examples/tabletop.yaml" --export "$tmp/m.ttl" 2>"$tmp/err")
[[ $? -eq 2 && -z $out && $(cat "$tmp/err") == *"--model"* ]] || fail "a Turtle export without --model: '$(cat "$tmp/err")'"
"$vantage" run "$root/examples/tabletop.yaml" --export "$tmp/m.ttl" --model JIDO >/dev/null && grep -q '@prefix' "$tmp/m.ttl" \
  || fail "the Turtle export of JIDO failed"
rm -rf "$tmp"

rm -f /tmp/vantage_cli_err.$$
if [[ $failures -eq 0 ]]; then echo "cli: all checks passed"; else echo "cli: $failures check(s) failed"; exit 1; fi
