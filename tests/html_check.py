#!/usr/bin/env python3
"""html_check.py FILE...: is each file a self-contained, well-formed HTML report?

Checked with the standard library's html.parser (no browser needed):
  - a doctype, <html lang>, <meta charset>, a non-empty <title>;
  - balanced tags: every element closed, in order (void elements excepted; SVG elements may
    close themselves with "/>"); nothing after </html>;
  - nothing fetched from elsewhere: no <script>, <link>, <img>, <iframe>, <object>, <embed>,
    <base>, <audio>, <video>, <source> or <meta http-equiv=refresh>; no src, srcset, data,
    poster, action or formaction attribute; every href and xlink:href an in-page "#id"; in
    style sheets and style attributes no @import and no url() other than "url(#id)";
  - ids unique in the page, and every "#id" a link or url() names exists;
  - every <svg> has a viewBox of four numbers with width and height > 0, or width and height
    attributes > 0.
Prints "ok: FILE" or "FAILED: FILE: why" per file and ends with "N passed, N failed"; exit
status 1 if any failed.
"""
import re
import sys
from html.parser import HTMLParser

VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}
FETCHING = {"script", "link", "img", "iframe", "object", "embed", "base", "audio", "video", "source", "frame",
            "frameset", "applet", "picture"}
FETCH_ATTRS = {"src", "srcset", "data", "poster", "action", "formaction", "background", "codebase", "archive",
               "longdesc", "manifest", "ping"}
URL_RE = re.compile(r"url\(\s*(['\"]?)([^)'\"]*)\1\s*\)", re.I)


def positive(s):
    try:
        return float(re.sub(r"(px|pt)$", "", s.strip())) > 0
    except ValueError:
        return False


class Checker(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.problems = []
        self.stack = []
        self.ids = {}
        self.refs = []
        self.doctype = False
        self.charset = False
        self.lang = False
        self.title = None
        self.in_title = False
        self.in_style = False
        self.closed_html = False
        self.svgs = 0

    def problem(self, what):
        line, col = self.getpos()
        self.problems.append("line %d: %s" % (line, what))

    def handle_decl(self, decl):
        if decl.lower().startswith("doctype html"):
            self.doctype = True

    def check_css(self, text):
        if re.search(r"@import", text, re.I):
            self.problem("@import in a style")
        for m in URL_RE.finditer(text):
            target = m.group(2).strip()
            if not target.startswith("#"):
                self.problem("url(%s) fetches from elsewhere" % target)
            else:
                self.refs.append(target[1:])

    def attrs_check(self, tag, attrs):
        for name, value in attrs:
            name = name.lower()
            value = value or ""
            if name == "id":
                if value in self.ids:
                    self.problem("id %r used twice (first on line %d)" % (value, self.ids[value]))
                self.ids.setdefault(value, self.getpos()[0])
            if name in FETCH_ATTRS:
                self.problem("<%s %s=%r> fetches a resource" % (tag, name, value))
            if name in ("href", "xlink:href"):
                if not value.startswith("#"):
                    self.problem("<%s %s=%r> links out of the page" % (tag, name, value))
                else:
                    self.refs.append(value[1:])
            if name == "style" or name in ("clip-path", "fill", "stroke", "mask", "filter", "marker-start",
                                           "marker-end", "marker-mid"):
                self.check_css(value)
            if re.match(r"\s*(javascript|data|file|https?|ftp):", value, re.I) or value.strip().startswith("//"):
                self.problem("<%s %s=%r> is a URL" % (tag, name, value))
            if name.startswith("on"):
                self.problem("<%s %s> is a script" % (tag, name))
        if tag == "meta":
            d = {k.lower(): (v or "") for k, v in attrs}
            if "charset" in d:
                self.charset = True
            if d.get("http-equiv", "").lower() == "refresh":
                self.problem("<meta http-equiv=refresh>")
        if tag == "html" and any(k.lower() == "lang" and v for k, v in attrs):
            self.lang = True
        if tag == "svg":
            self.svgs += 1
            d = {k.lower(): (v or "") for k, v in attrs}
            box = d.get("viewbox", "").replace(",", " ").split()
            ok_box = len(box) == 4 and all(re.match(r"^-?[0-9.eE+-]+$", b) for b in box) and \
                float(box[2]) > 0 and float(box[3]) > 0
            ok_size = positive(d.get("width", "")) and positive(d.get("height", ""))
            if not (ok_box or ok_size):
                self.problem("<svg> without a viewBox or width and height > 0: %r" % d)

    def handle_starttag(self, tag, attrs):
        tag = tag.lower()
        if self.closed_html:
            self.problem("<%s> after </html>" % tag)
        if tag in FETCHING:
            self.problem("<%s> fetches or runs something" % tag)
        self.attrs_check(tag, attrs)
        if tag == "title":
            self.in_title = True
            self.title = ""
        if tag == "style":
            self.in_style = True
        if tag not in VOID:
            self.stack.append((tag, self.getpos()[0]))

    def handle_startendtag(self, tag, attrs):
        tag = tag.lower()
        if tag in FETCHING:
            self.problem("<%s> fetches or runs something" % tag)
        self.attrs_check(tag, attrs)
        in_svg = any(t == "svg" for t, _ in self.stack) or tag == "svg"
        if tag not in VOID and not in_svg:
            self.problem("<%s/> closes itself outside SVG (HTML does not)" % tag)

    def handle_endtag(self, tag):
        tag = tag.lower()
        if tag in VOID:
            return
        if not self.stack:
            self.problem("</%s> closes nothing" % tag)
            return
        top, line = self.stack[-1]
        if top != tag:
            self.problem("</%s> closes <%s> of line %d" % (tag, top, line))
            # resynchronize on the nearest open element of that name, if any
            for i in range(len(self.stack) - 1, -1, -1):
                if self.stack[i][0] == tag:
                    del self.stack[i:]
                    break
            return
        self.stack.pop()
        if tag == "title":
            self.in_title = False
        if tag == "style":
            self.in_style = False
        if tag == "html":
            self.closed_html = True

    def handle_data(self, data):
        if self.in_title:
            self.title += data
        if self.in_style:
            self.check_css(data)
        if self.closed_html and data.strip():
            self.problem("text after </html>")

    def finish(self):
        for tag, line in self.stack:
            self.problems.append("<%s> of line %d is never closed" % (tag, line))
        if not self.doctype:
            self.problems.append("no <!DOCTYPE html>")
        if not self.lang:
            self.problems.append("no <html lang>")
        if not self.charset:
            self.problems.append("no <meta charset>")
        if not self.title or not self.title.strip():
            self.problems.append("no title")
        for ref in self.refs:
            if ref and ref not in self.ids:
                self.problems.append("#%s names no element" % ref)


def check(path):
    with open(path, encoding="utf-8") as fp:
        text = fp.read()
    c = Checker()
    c.feed(text)
    c.close()
    c.finish()
    return c.problems, c.svgs


def main(args):
    passed = failed = 0
    for path in args:
        try:
            problems, svgs = check(path)
        except (OSError, UnicodeDecodeError) as e:
            problems, svgs = ["cannot read: %s" % e], 0
        if problems:
            failed += 1
            print("FAILED: %s: %s%s" % (path, "; ".join(problems[:8]),
                                        " (and %d more)" % (len(problems) - 8) if len(problems) > 8 else ""))
        else:
            passed += 1
            print("ok: %s (%d pictures)" % (path, svgs))
    print("%d passed, %d failed" % (passed, failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
