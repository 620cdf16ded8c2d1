//! The one self-contained HTML page of a golden run: per case, expected and actual side by side,
//! toggle, swipe and difference views, with every image embedded as a data URI.

use std::fmt::Write as _;
use std::path::Path;

use base64::Engine as _;

use super::{CaseResult, CheckReport};

const STYLE: &str = "body{font:14px system-ui,sans-serif;margin:1.5em;background:#1b1b1f;color:#ddd}
h1{font-size:1.3em}.case{border:1px solid #444;border-radius:6px;margin:1em 0;padding:.8em}
.badge{display:inline-block;padding:.1em .6em;border-radius:4px;font-weight:600;margin-left:.5em}
.identical{background:#1f6f3f}.within_tolerance{background:#6f6a1f}.different,.error{background:#8a2430}
.views button{margin-right:.3em}.stage{position:relative;display:inline-block;margin-top:.5em}
.stage img{image-rendering:pixelated;display:block;max-width:90vw}.pair{display:flex;gap:1em;flex-wrap:wrap}
.over{position:absolute;left:0;top:0;overflow:hidden}.hidden{display:none}table{border-collapse:collapse}
td{padding:0 .8em 0 0}small{color:#999}";

const SCRIPT: &str = "function mode(id,m){const c=document.getElementById(id);
for(const v of c.querySelectorAll('[data-view]'))v.classList.toggle('hidden',v.dataset.view!==m);}
function flip(id){const i=document.getElementById(id+'-toggle');const s=i.dataset.showing==='expected'?'actual':'expected';
i.src=i.dataset[s];i.dataset.showing=s;}
function swipe(id,v){const o=document.getElementById(id+'-over');o.style.width=v+'%';}
window.addEventListener('load',()=>{const imgs=[...document.images];
document.body.dataset.imagesLoaded=imgs.filter(i=>i.complete&&i.naturalWidth>0).length;
document.body.dataset.imagesTotal=imgs.length;});";

fn data_uri(path: &Path) -> Option<String> {
    let bytes = std::fs::read(path).ok()?;
    Some(format!("data:image/png;base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes)))
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn case_html(out: &mut String, index: usize, case: &CaseResult) {
    let id = format!("c{index}");
    let (class, label) = match (&case.verdict, &case.error) {
        (Some(v), _) => {
            let s =
                serde_json::to_value(v).ok().and_then(|v| v.as_str().map(str::to_owned)).unwrap_or_default();
            (s.clone(), s.replace('_', " "))
        }
        (None, _) => ("error".to_string(), "error".to_string()),
    };
    let _ = write!(
        out,
        "<div class=\"case\" id=\"{id}\"><b>{}</b><span class=\"badge {class}\">{label}</span>",
        escape(&case.name)
    );
    if let Some(error) = &case.error {
        let _ = write!(out, "<p>{}</p>", escape(error));
    }
    if let Some(c) = &case.comparison {
        let _ = write!(
            out,
            "<table><tr><td>max diff {:.3} levels</td><td>mean {:.4}</td><td>failing {:.4} %</td><td>NaN/inf px {}</td>{}</tr></table>",
            c.max_diff,
            c.mean_diff,
            c.failing_fraction * 100.0,
            c.non_finite_pixels,
            c.flip_mean.map_or(String::new(), |f| format!("<td>FLIP mean {f:.4}</td>"))
        );
        for failure in &c.failures {
            let _ = write!(out, "<div><small>{}</small></div>", escape(failure));
        }
    }
    let expected = data_uri(&case.artifacts.join("expected.png"));
    let actual = data_uri(&case.artifacts.join("actual_view.png"));
    let diff = data_uri(&case.artifacts.join("diff.png"));
    if let (Some(e), Some(a)) = (expected, actual) {
        let _ = write!(
            out,
            "<div class=\"views\"><button onclick=\"mode('{id}','side')\">side by side</button>\
<button onclick=\"mode('{id}','toggle')\">toggle</button><button onclick=\"mode('{id}','swipe')\">swipe</button>\
<button onclick=\"mode('{id}','diff')\">difference</button></div>\
<div data-view=\"side\" class=\"pair\"><div class=\"stage\"><small>expected</small><img src=\"{e}\" alt=\"expected\"></div>\
<div class=\"stage\"><small>actual</small><img src=\"{a}\" alt=\"actual\"></div></div>\
<div data-view=\"toggle\" class=\"hidden\"><div class=\"stage\"><small>click to flip</small>\
<img id=\"{id}-toggle\" src=\"{e}\" data-expected=\"{e}\" data-actual=\"{a}\" data-showing=\"expected\" onclick=\"flip('{id}')\" alt=\"toggle\"></div></div>\
<div data-view=\"swipe\" class=\"hidden\"><input type=\"range\" min=\"0\" max=\"100\" value=\"50\" oninput=\"swipe('{id}',this.value)\">\
<div class=\"stage\"><img src=\"{a}\" alt=\"actual\"><div class=\"over\" id=\"{id}-over\" style=\"width:50%\"><img src=\"{e}\" alt=\"expected\"></div></div>\
<small>left: expected, right: actual</small></div>"
        );
        if let Some(d) = diff {
            let _ = write!(out, "<div data-view=\"diff\" class=\"hidden\"><div class=\"stage\"><img src=\"{d}\" alt=\"difference\"></div></div>");
        }
    }
    out.push_str("</div>\n");
}

/// The report page.
#[must_use]
pub fn html(report: &CheckReport) -> String {
    let passed = report.cases.iter().filter(|c| c.passed()).count();
    let mut out = format!(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>yanimoji golden report</title><style>{STYLE}</style>\
<script>{SCRIPT}</script></head><body><h1>yanimoji golden report: {passed} of {} passed</h1>\n",
        report.cases.len()
    );
    if !report.unreferenced.is_empty() {
        out.push_str("<p>Goldens no case references:</p><ul>");
        for p in &report.unreferenced {
            let _ = write!(out, "<li>{}</li>", escape(&p.display().to_string()));
        }
        out.push_str("</ul>");
    }
    for (i, case) in report.cases.iter().enumerate() {
        case_html(&mut out, i, case);
    }
    out.push_str("</body></html>\n");
    out
}
