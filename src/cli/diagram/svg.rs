//! A hand-laid SVG of the power flow, in the spirit of the paper's Fig. 4:
//! the members in a column, the gear sets to their right, the engine, the
//! shift elements and the load to their left, each placed level with the
//! members it is connected to. Arrows point in the direction of the power
//! flow, labelled with the fraction of the input power and wider for larger
//! |fraction|; circulation-loop edges are red, ports without power dashed
//! grey; split and merge nodes carry a badge. The text is written directly (no Graphviz needed).

use super::{FlowDiagram, Kind, fraction_label};
use std::fmt::Write;

const WIDTH: f64 = 820.0;
const TOP: f64 = 125.0;
const ROW: f64 = 78.0;
const X_LEFT: f64 = 120.0;
const X_MEMBER: f64 = 410.0;
const X_SET: f64 = 700.0;
const FLOW: &str = "#1f4e79";
const LOOP: &str = "#d62728";
const IDLE: &str = "#999999";
const SPLIT: &str = "#2e7d32";
const MERGE: &str = "#6a3d9a";
/// Length of an arrowhead, px.
const HEAD: f64 = 11.0;

/// Escapes text for XML content and attribute values.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\n' && c != '\t' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// Node geometry: centre and shape.
#[derive(Clone, Copy)]
struct Place {
    x: f64,
    y: f64,
    /// Half width and half height.
    hw: f64,
    hh: f64,
    /// Ellipse (else rectangle).
    round: bool,
}

/// An axis-aligned box.
#[derive(Clone, Copy)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
}

impl Place {
    /// The bounding box.
    fn rect(&self) -> Rect {
        Rect {
            x0: self.x - self.hw,
            y0: self.y - self.hh,
            x1: self.x + self.hw,
            y1: self.y + self.hh,
        }
    }

    /// The point where the ray from the centre towards (dx, dy) leaves the
    /// shape.
    fn boundary(&self, dx: f64, dy: f64) -> (f64, f64) {
        let len = dx.hypot(dy);
        if len == 0.0 {
            return (self.x, self.y);
        }
        let t = if self.round {
            1.0 / ((dx / self.hw).powi(2) + (dy / self.hh).powi(2)).sqrt()
        } else {
            let tx = if dx == 0.0 {
                f64::INFINITY
            } else {
                self.hw / dx.abs()
            };
            let ty = if dy == 0.0 {
                f64::INFINITY
            } else {
                self.hh / dy.abs()
            };
            tx.min(ty)
        };
        (self.x + t * dx, self.y + t * dy)
    }
}

/// Vertical positions for one column: wanted positions, kept in order and at
/// least `ROW` apart.
fn spread(wanted: &mut [(usize, f64)]) {
    wanted.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let mut last = f64::NEG_INFINITY;
    for w in wanted.iter_mut() {
        w.1 = w.1.max(last + ROW).max(TOP);
        last = w.1;
    }
}

/// Lays out the nodes; `None` for nodes not drawn (non-members without
/// edges).
fn layout(d: &FlowDiagram) -> Vec<Option<Place>> {
    let mut places: Vec<Option<Place>> = vec![None; d.nodes.len()];
    let mut member_y = Vec::new();
    for (i, n) in d.nodes.iter().enumerate() {
        if n.kind == Kind::Member {
            let y = TOP + ROW * member_y.len() as f64;
            member_y.push((i, y));
            places[i] = Some(Place {
                x: X_MEMBER,
                y,
                hw: 50.0,
                hh: 17.0,
                round: false,
            });
        }
    }
    let mean_member_y = if member_y.is_empty() {
        TOP
    } else {
        member_y.iter().map(|m| m.1).sum::<f64>() / member_y.len() as f64
    };
    let mut left = Vec::new();
    let mut right = Vec::new();
    for (i, n) in d.nodes.iter().enumerate() {
        if n.kind == Kind::Member {
            continue;
        }
        let ys: Vec<f64> = d
            .edges
            .iter()
            .filter_map(|e| {
                let other = if e.from == i {
                    e.to
                } else if e.to == i {
                    e.from
                } else {
                    return None;
                };
                member_y.iter().find(|m| m.0 == other).map(|m| m.1)
            })
            .collect();
        if ys.is_empty() {
            continue;
        }
        let y = ys.iter().sum::<f64>() / ys.len() as f64;
        let y = if y.is_finite() { y } else { mean_member_y };
        if n.kind == Kind::GearSet {
            right.push((i, y));
        } else {
            left.push((i, y));
        }
    }
    spread(&mut left);
    spread(&mut right);
    for &(i, y) in &left {
        let box_like = matches!(d.nodes[i].kind, Kind::Engine | Kind::Load);
        places[i] = Some(Place {
            x: X_LEFT,
            y,
            hw: if box_like { 44.0 } else { 40.0 },
            hh: if box_like { 17.0 } else { 20.0 },
            round: !box_like,
        });
    }
    for &(i, y) in &right {
        places[i] = Some(Place {
            x: X_SET,
            y,
            hw: 44.0,
            hh: 24.0,
            round: true,
        });
    }
    places
}

/// Renders the diagram as a standalone SVG document.
pub fn render(d: &FlowDiagram) -> String {
    let places = layout(d);
    let bottom = places
        .iter()
        .flatten()
        .map(|p| p.y + p.hh)
        .fold(TOP, f64::max);
    let legend_y = bottom + 50.0;
    let height = legend_y + 90.0;
    let mut s = String::new();
    let _ = writeln!(s, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH:.0}" height="{height:.0}" viewBox="0 0 {WIDTH:.0} {height:.0}" font-family="Helvetica, Arial, sans-serif">"#
    );
    let _ = writeln!(s, "  <title>{}</title>", esc(&d.title));
    let _ = writeln!(s, "  <defs>");
    for (id, colour) in [("arrow-flow", FLOW), ("arrow-loop", LOOP)] {
        let _ = writeln!(
            s,
            r#"    <marker id="{id}" viewBox="0 0 10 10" refX="0" refY="5" markerUnits="userSpaceOnUse" markerWidth="{HEAD}" markerHeight="12" orient="auto"><path d="M0,0 L10,5 L0,10 z" fill="{colour}"/></marker>"#
        );
    }
    let _ = writeln!(s, "  </defs>");
    let _ = writeln!(
        s,
        r#"  <rect x="0" y="0" width="{WIDTH:.0}" height="{height:.0}" fill="white"/>"#
    );
    let _ = writeln!(
        s,
        r#"  <text x="{:.0}" y="34" font-size="17" text-anchor="middle" font-weight="bold">{}</text>"#,
        WIDTH / 2.0,
        esc(&d.title)
    );
    let _ = writeln!(
        s,
        r##"  <text x="{:.0}" y="56" font-size="12" text-anchor="middle" fill="#555">fractions of the input power; {} circulation loop{}</text>"##,
        WIDTH / 2.0,
        d.loops,
        if d.loops == 1 { "" } else { "s" }
    );
    for (x, label) in [
        (X_LEFT, "engine, shift elements, load"),
        (X_MEMBER, "members"),
        (X_SET, "gear sets"),
    ] {
        let _ = writeln!(
            s,
            r##"  <text x="{x:.0}" y="82" font-size="12" text-anchor="middle" fill="#777">{label}</text>"##
        );
    }

    // Edges first, then their labels, nodes on top.
    let _ = writeln!(s, r#"  <g id="edges">"#);
    let mut taken: Vec<Rect> = places.iter().flatten().map(|p| p.rect()).collect();
    let mut labels = String::new();
    for e in &d.edges {
        let (Some(a), Some(b)) = (places[e.from], places[e.to]) else {
            continue;
        };
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let (x1, y1) = a.boundary(dx, dy);
        let (x2, y2) = b.boundary(-dx, -dy);
        let len = (x2 - x1).hypot(y2 - y1).max(1e-9);
        let shorten = if e.idle { 0.0 } else { HEAD.min(len * 0.5) };
        let (x2, y2) = (
            x2 - (x2 - x1) / len * shorten,
            y2 - (y2 - y1) / len * shorten,
        );
        let names_port = [e.from, e.to]
            .iter()
            .any(|&i| d.nodes[i].kind == Kind::GearSet);
        let value = if e.idle {
            "0".to_string()
        } else {
            fraction_label(e.fraction)
        };
        let label = if names_port {
            format!("{} {value}", e.port)
        } else {
            value
        };
        let (colour, class) = if e.idle {
            (IDLE, "idle")
        } else if e.in_loop {
            (LOOP, "loop")
        } else {
            (FLOW, "flow")
        };
        let style = if e.idle {
            r#" stroke-width="1.2" stroke-dasharray="5,4""#.to_string()
        } else {
            let marker = if e.in_loop {
                "arrow-loop"
            } else {
                "arrow-flow"
            };
            format!(
                r#" stroke-width="{:.2}" marker-end="url(#{marker})""#,
                1.2 + 2.2 * e.fraction.abs().min(2.5)
            )
        };
        let _ = writeln!(
            s,
            r#"    <line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{colour}"{style} class="{class}"><title>{} → {}: {}</title></line>"#,
            esc(&d.nodes[e.from].name),
            esc(&d.nodes[e.to].name),
            esc(&label)
        );
        // The first spot along the edge where the label overlaps nothing.
        let w = 6.3 * label.chars().count() as f64 + 8.0;
        let h = 15.0;
        let spot = |t: f64| {
            let (cx, cy) = (x1 + (x2 - x1) * t, y1 + (y2 - y1) * t);
            Rect {
                x0: cx - w / 2.0,
                y0: cy - h / 2.0,
                x1: cx + w / 2.0,
                y1: cy + h / 2.0,
            }
        };
        let rect = [0.5, 0.38, 0.62, 0.28, 0.72, 0.2, 0.8]
            .into_iter()
            .map(spot)
            .find(|r| !taken.iter().any(|t| t.overlaps(r)))
            .unwrap_or_else(|| spot(0.5));
        taken.push(rect);
        let _ = writeln!(
            labels,
            r#"    <rect x="{:.1}" y="{:.1}" width="{w:.1}" height="{h:.1}" rx="3" fill="white" fill-opacity="0.9"/><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle" fill="{colour}">{}</text>"#,
            rect.x0,
            rect.y0,
            (rect.x0 + rect.x1) / 2.0,
            rect.y1 - 4.0,
            esc(&label)
        );
    }
    let _ = writeln!(s, "  </g>");
    let _ = writeln!(s, r#"  <g id="labels">"#);
    s.push_str(&labels);
    let _ = writeln!(s, "  </g>");

    let _ = writeln!(s, r#"  <g id="nodes">"#);
    for (i, n) in d.nodes.iter().enumerate() {
        let Some(p) = places[i] else {
            continue;
        };
        let (fill, stroke) = match n.kind {
            Kind::Member => ("#e8eef7", "#1f4e79"),
            Kind::GearSet => ("#fff2cc", "#b8860b"),
            Kind::Shift => ("#e2f0d9", "#4d7c0f"),
            Kind::Engine => ("#f4cccc", "#a61c00"),
            Kind::Load => ("#d9d2e9", "#5b3f8c"),
        };
        if p.round {
            let _ = writeln!(
                s,
                r#"    <ellipse cx="{:.1}" cy="{:.1}" rx="{:.1}" ry="{:.1}" fill="{fill}" stroke="{stroke}" stroke-width="1.5"/>"#,
                p.x, p.y, p.hw, p.hh
            );
        } else {
            let radius = if n.kind == Kind::Member { 3.0 } else { 10.0 };
            let _ = writeln!(
                s,
                r#"    <rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" rx="{radius}" fill="{fill}" stroke="{stroke}" stroke-width="1.5"/>"#,
                p.x - p.hw,
                p.y - p.hh,
                2.0 * p.hw,
                2.0 * p.hh
            );
        }
        let _ = writeln!(
            s,
            r#"    <text x="{:.1}" y="{:.1}" font-size="14" text-anchor="middle">{}</text>"#,
            p.x,
            p.y + 5.0,
            esc(&n.name)
        );
        let badges: Vec<(String, &str)> = [(&n.split, "split", SPLIT), (&n.merge, "merge", MERGE)]
            .into_iter()
            .filter_map(|(j, word, colour)| {
                j.as_ref().map(|port| {
                    let text = if port.is_empty() {
                        word.to_string()
                    } else {
                        format!("{word} @ {port}")
                    };
                    (text, colour)
                })
            })
            .collect();
        let total: f64 = badges
            .iter()
            .map(|(t, _)| badge_width(t) + 4.0)
            .sum::<f64>()
            - 4.0;
        let mut x = p.x - total / 2.0;
        for (text, colour) in &badges {
            let w = badge_width(text);
            let y = p.y - p.hh - 17.0;
            let _ = writeln!(
                s,
                r#"    <rect x="{x:.1}" y="{y:.1}" width="{w:.1}" height="14" rx="7" fill="{colour}"/><text x="{:.1}" y="{:.1}" font-size="10" text-anchor="middle" fill="white">{}</text>"#,
                x + w / 2.0,
                y + 10.5,
                esc(text)
            );
            x += w + 4.0;
        }
    }
    let _ = writeln!(s, "  </g>");

    // Legend.
    let _ = writeln!(s, r#"  <g id="legend" font-size="12">"#);
    let y = legend_y;
    let _ = writeln!(
        s,
        r#"    <line x1="40" y1="{y:.0}" x2="90" y2="{y:.0}" stroke="{FLOW}" stroke-width="3"/><text x="98" y="{:.0}">power flow (arrow: direction; width ∝ |fraction|)</text>"#,
        y + 4.0
    );
    let _ = writeln!(
        s,
        r#"    <line x1="420" y1="{y:.0}" x2="470" y2="{y:.0}" stroke="{LOOP}" stroke-width="3"/><text x="478" y="{:.0}">circulation loop</text>"#,
        y + 4.0
    );
    let y2 = y + 26.0;
    let _ = writeln!(
        s,
        r#"    <rect x="40" y="{:.0}" width="40" height="14" rx="7" fill="{SPLIT}"/><text x="60" y="{:.1}" font-size="10" text-anchor="middle" fill="white">split</text><text x="88" y="{:.0}">power splits here</text>"#,
        y2 - 10.0,
        y2 + 0.5,
        y2 + 2.0
    );
    let _ = writeln!(
        s,
        r#"    <rect x="420" y="{:.0}" width="46" height="14" rx="7" fill="{MERGE}"/><text x="443" y="{:.1}" font-size="10" text-anchor="middle" fill="white">merge</text><text x="474" y="{:.0}">power merges here</text>"#,
        y2 - 10.0,
        y2 + 0.5,
        y2 + 2.0
    );
    let y3 = y2 + 24.0;
    let _ = writeln!(
        s,
        r#"    <line x1="40" y1="{y3:.0}" x2="90" y2="{y3:.0}" stroke="{IDLE}" stroke-width="1.2" stroke-dasharray="5,4"/><text x="98" y="{:.0}">port without power (e.g. a braked member)</text>"#,
        y3 + 4.0
    );
    let _ = writeln!(s, "  </g>");
    let _ = writeln!(s, "</svg>");
    s
}

/// Width of a badge for `text` (10 px font).
fn badge_width(text: &str) -> f64 {
    10.0 + 5.6 * text.chars().count() as f64
}
