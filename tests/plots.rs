//! The plots the binary writes share one style (issue 23 F): `msd.svg`, `pdf.svg`,
//! `pdf_rescaled.svg` of one `stir run` and `scan.svg` of `stir scan` have the same font size
//! for each kind of text, tick labels that do not repeat and are written `10⁻³` (never
//! `1e-3`), and `pdf.svg` says how many of the times it shows.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

fn stir(cwd: &Path, args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_stir"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "stir {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `(text-anchor, dy, rotated, font-size, content)` of every `<text>` of `svg`.
fn texts(svg: &str) -> Vec<(String, String, bool, String, String)> {
    svg.split("<text")
        .skip(1)
        .map(|t| {
            let (tag, rest) = t.split_once('>').unwrap();
            let attr = |n: &str| {
                tag.split(&format!(" {n}=\""))
                    .nth(1)
                    .and_then(|v| v.split('"').next())
                    .unwrap_or("")
                    .to_string()
            };
            let content = rest.split("</text>").next().unwrap().trim().to_string();
            (
                attr("text-anchor"),
                attr("dy"),
                tag.contains("rotate("),
                attr("font-size"),
                content,
            )
        })
        .collect()
}

/// Font size of each kind of text: `axis` (the rotated y label and the x label), `ticks` (y
/// tick labels: right-aligned), `legend` and `caption` (left-aligned, by their `dy`), `title`
/// (the first text). Each kind must have one size.
fn fonts(svg: &str, name: &str) -> BTreeMap<&'static str, String> {
    let t = texts(svg);
    let mut kinds: BTreeMap<&'static str, Vec<String>> = BTreeMap::new();
    kinds.entry("title").or_default().push(t[0].3.clone());
    for (anchor, dy, rotated, size, _) in &t[1..] {
        let kind = match (anchor.as_str(), dy.as_str(), rotated) {
            (_, _, true) => "axis",
            ("middle", "-0.5ex", false) => "axis",
            ("end", "0.5ex", false) => "ticks",
            ("middle", "0.76em", false) => "ticks",
            ("start", "0.5ex", false) => "legend",
            ("start", "0.76em", false) => "caption",
            _ => continue,
        };
        kinds.entry(kind).or_default().push(size.clone());
    }
    kinds
        .into_iter()
        .map(|(k, sizes)| {
            assert!(
                sizes.iter().all(|s| *s == sizes[0]),
                "{name}: {k} in sizes {sizes:?}"
            );
            (k, sizes[0].clone())
        })
        .collect()
}

/// The y tick labels (right-aligned texts) and the x ones (centred texts below the chart,
/// after the title) of `svg`, each axis's labels all different.
fn check_ticks(svg: &str, name: &str) {
    let t = texts(svg);
    let y: Vec<&String> = t
        .iter()
        .filter(|x| x.0 == "end" && x.1 == "0.5ex" && !x.2)
        .map(|x| &x.4)
        .collect();
    let x: Vec<&String> = t[1..]
        .iter()
        .filter(|x| x.0 == "middle" && x.1 == "0.76em" && !x.2)
        .map(|x| &x.4)
        .collect();
    for (axis, labels) in [("x", &x), ("y", &y)] {
        assert!(labels.len() >= 2, "{name}: {axis} ticks {labels:?}");
        let mut u = labels.to_vec();
        u.sort();
        u.dedup();
        assert_eq!(
            u.len(),
            labels.len(),
            "{name}: a {axis} tick repeats: {labels:?}"
        );
    }
    // No number in exponent form anywhere (ticks, legend, caption).
    for (.., c) in &t {
        let b = c.as_bytes();
        let bad = b.windows(3).any(|w| {
            w[0].is_ascii_digit() && w[1] == b'e' && (w[2].is_ascii_digit() || w[2] == b'-')
        });
        assert!(!bad, "{name}: {c:?}");
    }
}

const SCENE: &str = r#"
version = 1
name = "plots"

[swimmer]
beta = 2.0
run = { law = "exponential", length = 20.0 }
tumble = { law = "uniform" }

[domain]
bc = "periodic"
box = 100.0

[suspension]
swimmers = 40

[tracers]
count = 40

[effects]
far_field = { exclusion = 1.0 }

[measure.msd]
duration = 400.0
realizations = 4
times = { log = [1.0, 400.0, 9] }

[measure.pdf]
times = { log = [1.0, 400.0, 9] }

[run]
seed = 3
"#;

#[test]
fn every_plot_of_the_binary_has_the_same_fonts_and_unique_ticks() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("plots.toml"), SCENE).unwrap();
    stir(d, &["run", "plots.toml", "--out", "run", "--quiet"]);
    stir(
        d,
        &[
            "scan",
            "--box",
            "250",
            "--bc",
            "antipodal",
            "--from",
            "0.1",
            "--to",
            "10",
            "--points",
            "3",
            "--samples",
            "1e4",
            "--out",
            "scan",
        ],
    );
    let read = |p: &str| std::fs::read_to_string(d.join(p)).unwrap();
    let msd = read("run/msd.svg");
    let reference = fonts(&msd, "msd.svg");
    assert_eq!(
        reference.keys().copied().collect::<Vec<_>>(),
        ["axis", "caption", "legend", "ticks", "title"]
    );
    check_ticks(&msd, "msd.svg");
    for name in ["run/pdf.svg", "run/pdf_rescaled.svg", "scan/scan.svg"] {
        let svg = read(name);
        assert_eq!(fonts(&svg, name), reference, "{name} against msd.svg");
        check_ticks(&svg, name);
    }
    // Nine times measured, six drawn: the caption says so.
    for name in ["run/pdf.svg", "run/pdf_rescaled.svg"] {
        assert!(
            read(name).contains("6 of 9 times shown; all in pdf.csv."),
            "{name}"
        );
    }
}
