"""How the HTML report shows file paths and long words: relative to the checked files'
common folder with the full path on hover, wrapping between a path's names only."""

from __future__ import annotations

from usd_xform.report.page import LONGEST_RUN, breakable, value_html, value_text
from usd_xform.report.paths import PathView, common_directory


def test_the_common_directory_of_the_files_as_written():
    assert common_directory(["/show/seq/a.usda", "/show/seq/shot/b.usda"]) == "/show/seq"
    assert common_directory(["/show/seq/a.usda"]) == "/show/seq"
    assert common_directory(["assets/a.usda", "assets/b/c.usda"]) == "assets"
    assert common_directory(["/a.usda", "/b/c.usda"]) == ""  # nothing to take off but /
    assert common_directory(["a.usda", "/show/b.usda"]) == ""  # relative and absolute mixed
    assert common_directory(["a.usda"]) == "" and common_directory([]) == ""


def test_paths_under_the_folder_are_shortened_with_the_full_path_as_title():
    view = PathView(["/show/seq/a.usda", "/show/seq/shot/b.usda"])
    assert view.relative("/show/seq/shot/b.usda") == "shot/b.usda" and view.relative("/lib/x.usda") == "/lib/x.usda"
    assert view.path("/show/seq/shot/b.usda") == '<span class="path" title="/show/seq/shot/b.usda">shot/<wbr>b.usda</span>'
    assert view.path("/lib/x.usda") == "/<wbr>lib/<wbr>x.usda"  # elsewhere: whole, still wrapping
    message = "sublayer @./x.usda@ of /show/seq/shot/b.usda did not open (Cannot read @/show/seq/c.usda:ARGS@)"
    html = view.text(message)
    assert 'title="/show/seq/shot/b.usda">shot/<wbr>b.usda</span> did not open' in html
    assert "@<span class=\"path\" title=\"/show/seq/c.usda\">c.usda</span><span class='nw'>:ARGS@)</span>" in html
    assert view.text("/show/sequel/z.usda") == breakable("/show/sequel/z.usda")  # a prefix of a name is no folder
    hostile = PathView(["/show/<b>&'x'.usda"])
    assert hostile.path("/show/<b>&'x'.usda") == (
        '<span class="path" title="/show/&lt;b&gt;&amp;&#x27;x&#x27;.usda">&lt;b&gt;&amp;&#x27;x&#x27;.usda</span>')


def test_breakable_breaks_between_names_and_long_runs_only():
    assert breakable("a plain sentence") == "a plain sentence"
    assert breakable("/World/Set/Chair") == "/<wbr>World/<wbr>Set/<wbr>Chair"
    assert breakable("/World/Set/Chair", keep=20) == "/World/Set/Chair"
    assert breakable("op ([!invert!]xformOp:<type>)") == "op <span class='nw'>([!invert!]xformOp:&lt;type&gt;)</span>"
    run = "x" * (2 * LONGEST_RUN + 1)
    assert breakable(run).split("<wbr>") == ["x" * LONGEST_RUN, "x" * LONGEST_RUN, "x"]


def test_values_as_html_keep_the_text_form():
    value = {"assets": ["/show/a.mtlx", "<b>"], "n": 2.5, "ok": True, "none": None}
    assert value_text(value) == "{assets: [/show/a.mtlx, <b>], n: 2.5, ok: true, none: \u2014}"
    assert value_html(value) == "{assets: [/show/a.mtlx, &lt;b&gt;], n: 2.5, ok: true, none: \u2014}"
    assert value_html(["/show/a"], lambda s: f"<i>{s}</i>") == "[<i>/show/a</i>]"
