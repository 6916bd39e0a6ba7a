//! Bar charts as SVG, written by hand: clusters (scenarios) of slots (methods) of bars (ours, the paper's),
//! each bar stacked from segments (roles), with error bars, reference lines (the optimum), tooltips and
//! links to the episodes behind a bar.

use super::svg::{esc, num};
use std::fmt::Write as _;

/// How a bar segment is filled.
#[derive(Clone, Debug, PartialEq)]
pub enum Fill {
    Solid(&'static str),
    /// The paper's numbers: a light fill with diagonal stripes in the colour.
    Hatched(&'static str),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Bar {
    /// Stacked from the bottom.
    pub segments: Vec<(f64, Fill)>,
    /// Half-height of the error bar (one standard deviation) at the top of the stack.
    pub err: Option<f64>,
    pub tip: String,
    pub href: Option<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Slot {
    pub label: String,
    /// `None`: no value (drawn as an empty place with "—").
    pub bars: Vec<Option<Bar>>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Cluster {
    pub label: String,
    pub slots: Vec<Slot>,
    /// A horizontal reference line across the cluster (value, label).
    pub reference: Option<(f64, String)>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    pub id: String,
    pub title: String,
    pub y_label: String,
    pub clusters: Vec<Cluster>,
    pub legend: Vec<(String, Fill)>,
    /// Fixed top of the y axis (e.g. 1.0 for rates); otherwise from the data.
    pub y_max: Option<f64>,
    /// Format of tick labels as a percentage.
    pub percent: bool,
}

const BAR_W: f64 = 9.0;
const SLOT_GAP: f64 = 4.0;
const CLUSTER_GAP: f64 = 22.0;
const LEFT: f64 = 48.0;
const TOP: f64 = 30.0;
const PLOT_H: f64 = 180.0;

fn nice_max(v: f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return 1.0;
    }
    let mag = 10f64.powf(v.log10().floor());
    for m in [1.0, 2.0, 2.5, 5.0, 10.0] {
        if v <= m * mag {
            return m * mag;
        }
    }
    10.0 * mag
}

fn fill_attr(f: &Fill, chart_id: &str, pattern_of: &mut Vec<&'static str>) -> String {
    match f {
        Fill::Solid(c) => format!("fill=\"{c}\""),
        Fill::Hatched(c) => {
            let i = match pattern_of.iter().position(|p| p == c) {
                Some(i) => i,
                None => {
                    pattern_of.push(c);
                    pattern_of.len() - 1
                }
            };
            format!("fill=\"url(#{}-h{i})\" stroke=\"{c}\"", esc(chart_id))
        }
    }
}

/// Renders a chart.
pub fn render_chart(c: &Chart) -> String {
    let mut top = c.y_max.unwrap_or(0.0);
    for cl in &c.clusters {
        if let Some((r, _)) = &cl.reference {
            top = top.max(*r);
        }
        for b in cl.slots.iter().flat_map(|s| s.bars.iter().flatten()) {
            let sum: f64 = b.segments.iter().map(|(v, _)| v.max(0.0)).sum();
            top = top.max(sum + b.err.unwrap_or(0.0).max(0.0));
        }
    }
    let y_top = if c.y_max.is_some() {
        top.max(1e-9)
    } else {
        nice_max(top)
    };
    let y = |v: f64| TOP + PLOT_H - (v.max(0.0) / y_top).min(1.05) * PLOT_H;

    let mut body = String::new();
    let mut patterns: Vec<&'static str> = Vec::new();
    let mut x = LEFT + 10.0;
    for cl in &c.clusters {
        let x_start = x;
        for slot in &cl.slots {
            let slot_start = x;
            for bar in &slot.bars {
                match bar {
                    Some(b) => {
                        let mut base = 0.0;
                        let mut rects = String::new();
                        for (v, f) in &b.segments {
                            let v = if v.is_finite() { v.max(0.0) } else { 0.0 };
                            let (y0, y1) = (y(base + v), y(base));
                            let _ = write!(
                                rects,
                                "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" {}/>",
                                num(x),
                                num(y0),
                                num(BAR_W),
                                num((y1 - y0).max(0.0)),
                                fill_attr(f, &c.id, &mut patterns)
                            );
                            base += v;
                        }
                        if let Some(e) = b.err.filter(|e| e.is_finite() && *e > 0.0) {
                            let cx = x + BAR_W / 2.0;
                            let (ya, yb) = (y(base + e), y((base - e).max(0.0)));
                            let _ = write!(
                                rects,
                                "<path d=\"M{} {}V{}M{} {}H{}M{} {}H{}\" stroke=\"#222\" stroke-width=\"1\"/>",
                                num(cx),
                                num(ya),
                                num(yb),
                                num(cx - 2.5),
                                num(ya),
                                num(cx + 2.5),
                                num(cx - 2.5),
                                num(yb),
                                num(cx + 2.5)
                            );
                        }
                        let inner = format!("<g><title>{}</title>{rects}</g>", esc(&b.tip));
                        match &b.href {
                            Some(h) => {
                                let _ = write!(body, "<a href=\"{}\">{inner}</a>", esc(h));
                            }
                            None => body.push_str(&inner),
                        }
                    }
                    None => {
                        let _ = write!(
                            body,
                            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" fill=\"#999\" font-size=\"8\">—</text>",
                            num(x + BAR_W / 2.0),
                            num(TOP + PLOT_H - 3.0)
                        );
                    }
                }
                x += BAR_W;
            }
            let mid = (slot_start + x) / 2.0;
            let _ = write!(
                body,
                "<text transform=\"translate({},{}) rotate(-40)\" text-anchor=\"end\" font-size=\"8\">{}</text>",
                num(mid + 2.0),
                num(TOP + PLOT_H + 9.0),
                esc(&slot.label)
            );
            x += SLOT_GAP;
        }
        let x_end = x - SLOT_GAP;
        if let Some((r, label)) = &cl.reference {
            let yr = y(*r);
            let _ = write!(
                body,
                "<path d=\"M{} {}H{}\" stroke=\"#000\" stroke-width=\"1.4\" stroke-dasharray=\"5 3\"><title>{}</title></path>\
                 <text x=\"{}\" y=\"{}\" font-size=\"8\" text-anchor=\"end\">{}</text>",
                num(x_start - 3.0),
                num(yr),
                num(x_end + 3.0),
                esc(label),
                num(x_end + 3.0),
                num(yr - 2.0),
                esc(label)
            );
        }
        let _ = write!(
            body,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-weight=\"bold\">{}</text>",
            num((x_start + x_end) / 2.0),
            num(TOP + PLOT_H + 66.0),
            esc(&cl.label)
        );
        x = x_end + CLUSTER_GAP;
    }
    // Wide enough for the legend too.
    let legend_w: f64 = c
        .legend
        .iter()
        .map(|(label, _)| 24.0 + 6.0 * label.chars().count() as f64)
        .sum();
    let width = (x + 10.0).max(LEFT + 200.0).max(LEFT + legend_w + 10.0);
    let legend_y = TOP + PLOT_H + 84.0;
    let height = legend_y + 14.0;

    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"{}\" class=\"plot\" viewBox=\"0 0 {} {}\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"10\"><title>{}</title><defs>",
        esc(&c.id),
        num(width),
        num(height),
        num(width),
        num(height),
        esc(&c.title)
    );
    // Legend patterns may add hatches the bars did not use.
    let mut legend = String::new();
    let mut lx = LEFT;
    for (label, f) in &c.legend {
        let _ = write!(
            legend,
            "<rect x=\"{}\" y=\"{}\" width=\"10\" height=\"10\" {}/><text x=\"{}\" y=\"{}\">{}</text>",
            num(lx),
            num(legend_y - 9.0),
            fill_attr(f, &c.id, &mut patterns),
            num(lx + 14.0),
            num(legend_y),
            esc(label)
        );
        lx += 24.0 + 6.0 * label.chars().count() as f64;
    }
    for (i, colour) in patterns.iter().enumerate() {
        let _ = write!(
            s,
            "<pattern id=\"{}-h{i}\" width=\"4\" height=\"4\" patternUnits=\"userSpaceOnUse\" patternTransform=\"rotate(45)\">\
             <rect width=\"4\" height=\"4\" fill=\"#fff\"/><rect width=\"2\" height=\"4\" fill=\"{colour}\"/></pattern>",
            esc(&c.id)
        );
    }
    s.push_str("</defs>");
    let _ = write!(
        s,
        "<text x=\"{}\" y=\"16\" font-size=\"13\" font-weight=\"bold\">{}</text>",
        num(LEFT),
        esc(&c.title)
    );
    // Axis and ticks.
    let mut axis = String::new();
    for i in 0..=4 {
        let v = y_top * f64::from(i) / 4.0;
        let yy = y(v);
        let label = tick_label(v, y_top, c.percent);
        let _ = write!(
            axis,
            "<path d=\"M{} {}H{}\" stroke=\"#000\" stroke-opacity=\".1\"/><text x=\"{}\" y=\"{}\" text-anchor=\"end\" font-size=\"9\">{}</text>",
            num(LEFT),
            num(yy),
            num(width - 10.0),
            num(LEFT - 4.0),
            num(yy + 3.0),
            esc(&label)
        );
    }
    let _ = write!(
        axis,
        "<path d=\"M{} {}V{}H{}\" stroke=\"#333\" fill=\"none\"/><text transform=\"translate(11,{}) rotate(-90)\" text-anchor=\"middle\" font-size=\"10\">{}</text>",
        num(LEFT),
        num(TOP),
        num(TOP + PLOT_H),
        num(width - 10.0),
        num(TOP + PLOT_H / 2.0),
        esc(&c.y_label)
    );
    s.push_str(&axis);
    s.push_str(&body);
    s.push_str(&legend);
    s.push_str("</svg>");
    s
}

/// A tick's label: whole numbers without decimals, others with as many as the axis needs (2.5, not "2").
fn tick_label(v: f64, y_top: f64, percent: bool) -> String {
    if percent {
        format!("{:.0}%", v * 100.0)
    } else if (v - v.round()).abs() < 1e-9 {
        format!("{v:.0}")
    } else if y_top >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_keep_their_decimals() {
        assert_eq!(tick_label(2.5, 10.0, false), "2.5");
        assert_eq!(tick_label(5.0, 10.0, false), "5");
        assert_eq!(tick_label(0.25, 1.0, false), "0.25");
        assert_eq!(tick_label(0.75, 1.0, true), "75%");
    }

    #[test]
    fn nice_tops() {
        assert_eq!(nice_max(0.0), 1.0);
        assert_eq!(nice_max(0.7), 1.0);
        assert_eq!(nice_max(7.6), 10.0);
        assert_eq!(nice_max(2.1), 2.5);
    }
}
