#!/usr/bin/env python3
"""tests/cinema/check_spec_d.py DIR.cdb: checks a Cinema database against Spec D as cinemascience's
reference validator (cinema_lib.spec.d.check_database) reads it: data.csv parses as RFC 4180 in
strict mode, the header row is all strings, unique, without surrounding whitespace; every row has
the header's number of fields and each column keeps one type (INTEGER, FLOAT or STRING) in every
row; the FILE column(s) are strings, the last columns and consecutive; every file they name exists.
Also: the header has phi and theta (the contract's columns) and at least one row. Prints one line
per problem and exits 1 when there is any, 0 otherwise."""
import csv
import os
import sys


def typeof(v):
    try:
        int(v)
        return "INTEGER"
    except ValueError:
        pass
    try:
        float(v.lower())
        return "FLOAT"
    except ValueError:
        return "STRING"


def main(db):
    problems = []
    path = os.path.join(db, "data.csv")
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f, strict=True, dialect="unix"))
    for r in rows:
        for col in r:
            s = col.strip()
            if s and col != s and s[0] == '"':
                problems.append("unescaped quote after whitespace: %r" % col)
    if len(rows) < 2:
        problems.append("no data rows")
        return problems
    header, first = rows[0], rows[1]
    if any(typeof(h) != "STRING" for h in header):
        problems.append("header fields are not all strings: %s" % header)
    if len(set(header)) != len(header):
        problems.append("header fields are not unique: %s" % header)
    if any(h != h.strip() for h in header):
        problems.append("whitespace around header fields: %s" % header)
    for need in ("phi", "theta"):
        if need not in header:
            problems.append("no %s column" % need)
    types = [typeof(v) for v in first]
    files = [i for i, h in enumerate(header) if h[:4] == "FILE"]
    if not files:
        problems.append("no FILE column")
    elif files[-1] != len(header) - 1 or files != list(range(files[0], len(header))):
        problems.append("FILE columns are not the last ones: %s" % header)
    for n, r in enumerate(rows[1:], 1):
        if len(r) != len(header):
            problems.append("row %d: %d fields, header has %d" % (n, len(r), len(header)))
            continue
        t = [typeof(v) for v in r]
        for c, (a, b) in enumerate(zip(t, types)):
            if a != b and not (r[c].lower() == "nan" and b == "STRING"):
                problems.append("row %d column %s: %s, first row has %s (%r)" % (n, header[c], a, b, r[c]))
        if any(v != v.strip() for v in r):
            problems.append("row %d: whitespace around a field" % n)
        for i in files:
            if typeof(r[i]) != "STRING":
                problems.append("row %d: FILE %r is not a string" % (n, r[i]))
            elif not os.path.isfile(os.path.join(db, r[i])):
                problems.append("row %d: file %s is missing" % (n, r[i]))
    return problems


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    found = main(sys.argv[1])
    for p in found:
        print("%s: %s" % (sys.argv[1], p))
    sys.exit(1 if found else 0)
