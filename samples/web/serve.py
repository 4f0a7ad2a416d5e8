#!/usr/bin/env python3
"""samples/web/serve.py: a static file server for the web viewer that answers HTTP range requests
(Python's http.server does not), for local use and for the browser tests.

    python3 samples/web/serve.py DIR [--port N] [--bind ADDR] [--no-ranges] [--port-file F]

--no-ranges ignores Range headers (every answer is the whole file, status 200), as some servers do;
--port 0 picks a free port, written to --port-file when given. Requests are logged to stderr with
their ranges, so a test can count the bytes a page fetched."""
import argparse
import http.server
import os
import re
import sys


class Handler(http.server.SimpleHTTPRequestHandler):
    ranges = True

    def send_head(self):
        path = self.translate_path(self.path)
        if os.path.isdir(path) or not os.path.isfile(path):
            return super().send_head()
        size = os.path.getsize(path)
        m = re.fullmatch(r"bytes=(\d+)-(\d*)", self.headers.get("Range", "").strip()) if self.ranges else None
        f = open(path, "rb")
        if not m:
            self.send_response(200)
            self.send_header("Content-Type", self.guess_type(path))
            self.send_header("Content-Length", str(size))
            if self.ranges:
                self.send_header("Accept-Ranges", "bytes")
            self.end_headers()
            self.byte_range = (0, size)
            return f
        start = int(m.group(1))
        end = min(int(m.group(2)) + 1 if m.group(2) else size, size)
        if start >= size or end <= start:
            f.close()
            self.send_response(416)
            self.send_header("Content-Range", f"bytes */{size}")
            self.send_header("Content-Length", "0")
            self.end_headers()
            return None
        f.seek(start)
        self.send_response(206)
        self.send_header("Content-Type", self.guess_type(path))
        self.send_header("Accept-Ranges", "bytes")
        self.send_header("Content-Range", f"bytes {start}-{end - 1}/{size}")
        self.send_header("Content-Length", str(end - start))
        self.end_headers()
        self.byte_range = (start, end)
        return f

    def copyfile(self, source, outputfile):
        start, end = getattr(self, "byte_range", (0, None))
        left = None if end is None else end - start
        while left is None or left > 0:
            chunk = source.read(1 << 16 if left is None else min(1 << 16, left))
            if not chunk:
                break
            outputfile.write(chunk)
            if left is not None:
                left -= len(chunk)
        sys.stderr.write(f"served {self.path} {start}-{end}\n")

    def end_headers(self):
        self.send_header("Cache-Control", "no-store")
        super().end_headers()

    def log_message(self, fmt, *args):
        pass


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir")
    ap.add_argument("--port", type=int, default=8000)
    ap.add_argument("--bind", default="127.0.0.1")
    ap.add_argument("--no-ranges", action="store_true")
    ap.add_argument("--port-file")
    a = ap.parse_args()
    Handler.ranges = not a.no_ranges
    Handler.extensions_map = {**http.server.SimpleHTTPRequestHandler.extensions_map, ".wasm": "application/wasm",
                              ".js": "text/javascript", ".olf": "application/octet-stream"}
    os.chdir(a.dir)
    httpd = http.server.ThreadingHTTPServer((a.bind, a.port), Handler)
    if a.port_file:
        with open(a.port_file + ".tmp", "w") as f:
            f.write(str(httpd.server_address[1]))
        os.replace(a.port_file + ".tmp", a.port_file)
    print(f"serving {a.dir} on http://{a.bind}:{httpd.server_address[1]}/"
          f"{' (ranges ignored)' if a.no_ranges else ''}", file=sys.stderr)
    httpd.serve_forever()


if __name__ == "__main__":
    main()
