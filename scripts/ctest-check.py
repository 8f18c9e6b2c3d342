#!/usr/bin/env python3
"""The checks scripts/test makes around each ctest run (docs/testing.md).

  ctest-check.py properties STAGE < ctest --show-only=json-v1 output
      every selected test has a TIMEOUT and exactly one of the labels fast, slow; prints the count
  ctest-check.py skips STAGE JUNIT_XML ALLOWLIST [--ci]
      lists every test that did not run (skipped or disabled) with ctest's reason; with --ci,
      fails when one of them is not on ALLOWLIST (lines `TEST_NAME  REASON`, '#' comments)
Exit status 0 when the check holds, 1 otherwise, with a message naming the tests.
"""
import json
import sys
import xml.etree.ElementTree as ET


def properties(stage):
    tests = json.load(sys.stdin).get("tests", [])
    bad = []
    for t in tests:
        props = {p["name"]: p["value"] for p in t.get("properties", [])}
        labels = props.get("LABELS", [])
        if isinstance(labels, str):
            labels = [labels]
        why = []
        if not props.get("TIMEOUT"):
            why.append("no TIMEOUT")
        speed = [l for l in labels if l in ("fast", "slow")]
        if len(speed) != 1:
            why.append("labels %s: needs exactly one of fast, slow" % (labels or "none"))
        if why:
            bad.append("%s (%s)" % (t["name"], "; ".join(why)))
    if bad:
        print("scripts/test [%s]: %d tests are not registered through fast_test or fast_test_properties "
              "(cmake/FastTargets.cmake):" % (stage, len(bad)), file=sys.stderr)
        for b in bad:
            print("  " + b, file=sys.stderr)
        return 1
    print("scripts/test [%s]: %d tests, each with a timeout and a fast/slow label" % (stage, len(tests)))
    return 0


def read_allowlist(path):
    allowed = {}
    try:
        with open(path) as f:
            for n, line in enumerate(f, 1):
                line = line.split("#", 1)[0].strip()
                if not line:
                    continue
                parts = line.split(None, 1)
                if len(parts) < 2:
                    print("%s:%d: '%s' has no reason: each line is `TEST_NAME  REASON`" % (path, n, line),
                          file=sys.stderr)
                    sys.exit(1)
                allowed[parts[0]] = parts[1]
    except FileNotFoundError:
        pass
    return allowed


def skips(stage, junit, allowlist, ci):
    root = ET.parse(junit).getroot()
    not_run = []
    for case in root.iter("testcase"):
        status = case.get("status", "")
        skipped = case.find("skipped")
        if status == "disabled":
            not_run.append((case.get("name"), "disabled"))
        elif skipped is not None:
            out = case.findtext("system-out") or ""
            # GoogleTest's own reason (the line after "Skipped"), when there is one.
            lines = [l.strip() for l in out.splitlines()]
            reason = skipped.get("message", "skipped")
            for i, l in enumerate(lines):
                if l.endswith("Skipped") and i + 1 < len(lines) and lines[i + 1]:
                    reason = lines[i + 1]
                    break
                if l.startswith("SKIP:"):
                    reason = l
                    break
            not_run.append((case.get("name"), reason))
    allowed = read_allowlist(allowlist)
    if not not_run:
        print("scripts/test [%s]: no test skipped" % stage)
        return 0
    print("scripts/test [%s]: %d tests did not run:" % (stage, len(not_run)))
    refused = []
    for name, reason in not_run:
        mark = "allowed: " + allowed[name] if name in allowed else "NOT on tests/skip-allowlist.txt"
        print("  %-70s %s  [%s]" % (name, reason, mark))
        if name not in allowed:
            refused.append(name)
    if refused and ci:
        print("scripts/test [%s]: FAILED: under CI a test may skip only when tests/skip-allowlist.txt names it "
              "with its reason; %d skipped tests are not there: %s" % (stage, len(refused), " ".join(refused)),
              file=sys.stderr)
        return 1
    return 0


def main(argv):
    if len(argv) >= 2 and argv[0] == "properties":
        return properties(argv[1])
    if len(argv) >= 4 and argv[0] == "skips":
        return skips(argv[1], argv[2], argv[3], "--ci" in argv[4:])
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
