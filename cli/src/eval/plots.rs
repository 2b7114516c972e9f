//! `tuck eval`'s two plots: the mean score after each action (like the paper's Fig. 9b) and each
//! strategy's mean final score.

use crate::overlay::{text_size, Canvas, BLACK, BLUE, CYAN, GREEN, MAGENTA, RED, YELLOW};
use std::path::Path;
use tuck_api::RgbImage;

const COLOURS: [[u8; 3]; 6] = [BLUE, RED, GREEN, MAGENTA, CYAN, YELLOW];

fn blank(width: u32, height: u32) -> Canvas {
    Canvas::from_image(&RgbImage {
        width,
        height,
        data: vec![255; (width * height * 3) as usize],
    })
}

/// Text scale of the plots: the 5×7 font doubled, legible at the PNG's own size.
const TEXT: u32 = 2;
const GRID: [u8; 3] = [225, 225, 225];
/// The plot area: left, top, width, height; the space around it holds the labels and the legend.
const LEFT: f64 = 64.0;
const TOP: f64 = 76.0;
const PLOT_W: f64 = 560.0;
const PLOT_H: f64 = 320.0;
const BOTTOM: f64 = 64.0;

/// A drawn plot and where its text and legend went (so tests can look there).
struct Plot {
    canvas: Canvas,
    /// The legend box: x0, y0, x1, y1 (exclusive).
    // Only the tests look at where the legend went.
    #[cfg_attr(not(test), allow(dead_code))]
    legend: [i64; 4],
    /// Every text box drawn, same form.
    labels: Vec<[i64; 4]>,
}

/// Text with its top-left corner at `pos`, remembered in `boxes`.
fn label(c: &mut Canvas, boxes: &mut Vec<[i64; 4]>, pos: [f64; 2], s: &str, scale: u32) {
    let (w, h) = text_size(s, scale);
    let (x, y) = (pos[0].round() as i64, pos[1].round() as i64);
    c.text([x as f64, y as f64], s, BLACK, scale);
    boxes.push([x, y, x + i64::from(w), y + i64::from(h)]);
}

/// Text centred horizontally on `cx`, its top at `top`.
fn label_centred(
    c: &mut Canvas,
    boxes: &mut Vec<[i64; 4]>,
    cx: f64,
    top: f64,
    s: &str,
    scale: u32,
) {
    let w = f64::from(text_size(s, scale).0);
    label(c, boxes, [(cx - w / 2.0).round(), top], s, scale);
}

/// The legend's size for these names: a swatch and the name on each row.
fn legend_size(names: &[&str]) -> (f64, f64) {
    let name_w = names
        .iter()
        .map(|n| text_size(n, TEXT).0)
        .max()
        .unwrap_or(0);
    (
        8.0 + 14.0 + 8.0 + f64::from(name_w) + 8.0,
        8.0 + 22.0 * names.len() as f64,
    )
}

/// A boxed legend with its top-left corner at (x, y): one colour swatch and name per strategy.
fn legend(c: &mut Canvas, x: f64, y: f64, names: &[&str]) -> [i64; 4] {
    let (w, h) = legend_size(names);
    let (x, y) = (x as i64, y as i64);
    let r = [x, y, x + w as i64, y + h as i64];
    c.frame(r[0], r[1], r[2], r[3], BLACK);
    for (k, name) in names.iter().enumerate() {
        let row = y + 8 + 22 * k as i64;
        c.rect(
            x + 8,
            row,
            x + 22,
            row + 14,
            COLOURS[k % COLOURS.len()],
            1.0,
        );
        c.text([(x + 30) as f64, row as f64], name, BLACK, TEXT);
    }
    r
}

/// A white canvas with room for the plot area and, right of it, a legend for `names`; the title on
/// top, the score axis with 0/25/50/75/100 ticks and grid lines, and the legend.
fn axes(title: &str, names: &[&str]) -> Plot {
    let (lw, lh) = legend_size(names);
    let legend_x = LEFT + PLOT_W + 24.0;
    let w = (legend_x + lw + 12.0).ceil();
    let h = (TOP + PLOT_H + BOTTOM).max(TOP + lh + 12.0).ceil();
    let mut c = blank(w as u32, h as u32);
    let mut labels = Vec::new();
    label_centred(&mut c, &mut labels, LEFT + PLOT_W / 2.0, 12.0, title, TEXT);
    // Horizontal, above the axis: the font has no rotated glyphs.
    label(&mut c, &mut labels, [LEFT - 20.0, 34.0], "score", TEXT);
    let bottom = TOP + PLOT_H;
    for k in 0..=4 {
        let y = bottom - PLOT_H * f64::from(k) / 4.0;
        if k > 0 {
            c.line([LEFT + 1.0, y], [LEFT + PLOT_W, y], GRID);
        }
        c.line([LEFT - 6.0, y], [LEFT, y], BLACK);
        let s = (25 * k).to_string();
        let (tw, th) = text_size(&s, TEXT);
        label(
            &mut c,
            &mut labels,
            [LEFT - 10.0 - f64::from(tw), y - f64::from(th / 2)],
            &s,
            TEXT,
        );
    }
    c.line([LEFT, bottom], [LEFT + PLOT_W, bottom], BLACK);
    c.line([LEFT, TOP], [LEFT, bottom], BLACK);
    let legend = legend(&mut c, legend_x, TOP, names);
    Plot {
        canvas: c,
        legend,
        labels,
    }
}

fn y_of(s: f64) -> f64 {
    TOP + PLOT_H - PLOT_H * (s / 100.0).clamp(0.0, 1.0)
}

/// Mean score after each action (the score before any is action 0), one line per strategy.
fn draw_score_over_steps(curves: &[(String, Vec<f64>)]) -> Plot {
    let names: Vec<&str> = curves.iter().map(|(n, _)| n.as_str()).collect();
    let mut p = axes("Mean score after each action", &names);
    let c = &mut p.canvas;
    let steps = curves
        .iter()
        .map(|(_, v)| v.len())
        .max()
        .unwrap_or(1)
        .max(2);
    let x = |i: usize| LEFT + PLOT_W * i as f64 / (steps - 1) as f64;
    let bottom = TOP + PLOT_H;
    // Label every action while the numbers fit side by side, else every 2nd, 5th, 10th, ...
    let widest = f64::from(text_size(&(steps - 1).to_string(), TEXT).0);
    let spacing = PLOT_W / (steps - 1) as f64;
    let stride = [1usize, 2, 5]
        .iter()
        .cycle()
        .scan(1usize, |ten, &k| {
            let s = k * *ten;
            if k == 5 {
                *ten *= 10;
            }
            Some(s)
        })
        .find(|&s| spacing * s as f64 >= widest + 12.0)
        .unwrap_or(steps);
    for i in (0..steps).step_by(stride) {
        c.line([x(i), bottom], [x(i), bottom + 6.0], BLACK);
        label_centred(c, &mut p.labels, x(i), bottom + 10.0, &i.to_string(), TEXT);
    }
    label_centred(
        c,
        &mut p.labels,
        LEFT + PLOT_W / 2.0,
        bottom + 34.0,
        "action",
        TEXT,
    );
    for (k, (_, v)) in curves.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        for i in 1..v.len() {
            c.line([x(i - 1), y_of(v[i - 1])], [x(i), y_of(v[i])], colour);
        }
        for (i, &s) in v.iter().enumerate() {
            c.dot([x(i), y_of(s)], 3.0, colour);
        }
    }
    p
}

/// `s` at the largest scale up to `TEXT` whose width fits `room`; if even the smallest does not, its
/// end after ".." (strategy names share their tree's prefix and differ in the planner at the end).
fn fitted(s: &str, room: f64) -> (String, u32) {
    for scale in (1..=TEXT).rev() {
        if f64::from(text_size(s, scale).0) <= room {
            return (s.to_string(), scale);
        }
    }
    let chars: Vec<char> = s.chars().collect();
    for n in (0..chars.len()).rev() {
        let cut = format!("..{}", chars[chars.len() - n..].iter().collect::<String>());
        if f64::from(text_size(&cut, 1).0) <= room || n == 0 {
            return (cut, 1);
        }
    }
    (String::new(), 1)
}

/// One bar per strategy: mean final score, its value above it and its name under it.
fn draw_strategies(bars: &[(String, f64)]) -> Plot {
    let names: Vec<&str> = bars.iter().map(|(n, _)| n.as_str()).collect();
    let mut p = axes("Mean final score per strategy", &names);
    let c = &mut p.canvas;
    let bottom = TOP + PLOT_H;
    let n = bars.len().max(1) as f64;
    let slot = PLOT_W / n;
    for (k, (name, v)) in bars.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let top = y_of(*v);
        let (x0, x1) = (
            LEFT + slot * (k as f64 + 0.2),
            LEFT + slot * (k as f64 + 0.8),
        );
        if v.is_finite() {
            c.rect(
                x0.round() as i64,
                top.round() as i64,
                x1.round() as i64 + 1,
                bottom as i64,
                colour,
                1.0,
            );
        }
        let centre = LEFT + slot * (k as f64 + 0.5);
        let value = if v.is_finite() {
            format!("{v:.1}")
        } else {
            "n/a".into()
        };
        let (value, scale) = fitted(&value, slot - 4.0);
        let th = f64::from(text_size(&value, scale).1);
        let above = if v.is_finite() { top } else { bottom };
        label_centred(c, &mut p.labels, centre, above - 6.0 - th, &value, scale);
        let (name, scale) = fitted(name, slot - 4.0);
        label_centred(c, &mut p.labels, centre, bottom + 10.0, &name, scale);
    }
    p
}

pub(super) fn plot_score_over_steps(
    path: &Path,
    curves: &[(String, Vec<f64>)],
) -> Result<(), String> {
    draw_score_over_steps(curves).canvas.write_png(path)
}

pub(super) fn plot_strategies(path: &Path, bars: &[(String, f64)]) -> Result<(), String> {
    draw_strategies(bars).canvas.write_png(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pixel(c: &Canvas, x: i64, y: i64) -> [u8; 3] {
        let i = ((y * i64::from(c.width) + x) * 3) as usize;
        [c.data[i], c.data[i + 1], c.data[i + 2]]
    }

    /// Pixels of `colour` inside `r`.
    fn count(c: &Canvas, r: [i64; 4], colour: [u8; 3]) -> usize {
        (r[1]..r[3])
            .flat_map(|y| (r[0]..r[2]).map(move |x| (x, y)))
            .filter(|&(x, y)| pixel(c, x, y) == colour)
            .count()
    }

    fn overlaps(a: [i64; 4], b: [i64; 4]) -> bool {
        a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]
    }

    /// Every text box and the legend inside the canvas, and no two of them overlapping.
    fn assert_layout(p: &Plot) {
        let all: Vec<[i64; 4]> = p.labels.iter().copied().chain([p.legend]).collect();
        for (i, &a) in all.iter().enumerate() {
            assert!(
                a[0] >= 0
                    && a[1] >= 0
                    && a[2] <= i64::from(p.canvas.width)
                    && a[3] <= i64::from(p.canvas.height),
                "{a:?} outside {}×{}",
                p.canvas.width,
                p.canvas.height
            );
            for &b in &all[i + 1..] {
                assert!(!overlaps(a, b), "{a:?} overlaps {b:?}");
            }
        }
    }

    fn curves() -> Vec<(String, Vec<f64>)> {
        vec![
            ("recover/ga".into(), vec![10.0, 40.0, 80.0, 100.0]),
            ("recover/pso".into(), vec![10.0, 30.0, 55.0, 71.4, 90.0]),
        ]
    }

    #[test]
    fn the_score_plot_has_a_legend_with_each_strategys_swatch_beside_the_axes() {
        let p = draw_score_over_steps(&curves());
        // Right of the plot area, so no curve can be what the test finds there.
        assert!(p.legend[0] as f64 > LEFT + PLOT_W, "{:?}", p.legend);
        for colour in [COLOURS[0], COLOURS[1]] {
            assert!(
                count(&p.canvas, p.legend, colour) >= 14 * 14,
                "swatch {colour:?} missing from the legend {:?}",
                p.legend
            );
        }
        // Only two strategies: the third colour is nowhere in it.
        assert_eq!(count(&p.canvas, p.legend, COLOURS[2]), 0);
        // The names are there: black text pixels right of the swatches.
        let names = [
            p.legend[0] + 30,
            p.legend[1] + 4,
            p.legend[2] - 1,
            p.legend[3] - 1,
        ];
        assert!(count(&p.canvas, names, BLACK) > 100);
        assert_layout(&p);
    }

    #[test]
    fn the_score_plot_labels_title_score_ticks_and_actions() {
        let p = draw_score_over_steps(&curves());
        // Title, "score", five score ticks, actions 0..=4, "action".
        assert_eq!(p.labels.len(), 1 + 1 + 5 + 5 + 1);
        for b in &p.labels {
            assert!(count(&p.canvas, *b, BLACK) > 0, "empty label {b:?}");
        }
        // The "100" tick is level with the top of the axis, "0" with the bottom.
        let tick = |i: usize| p.labels[2 + i];
        assert!(tick(4)[1] < TOP as i64 && tick(4)[3] > TOP as i64);
        assert!(tick(0)[1] < (TOP + PLOT_H) as i64 && tick(0)[3] > (TOP + PLOT_H) as i64);
        assert_layout(&p);
        // Many actions: fewer tick labels, still not overlapping.
        let long = vec![("a".to_string(), (0..120).map(f64::from).collect::<Vec<_>>())];
        let p = draw_score_over_steps(&long);
        assert!(p.labels.len() < 2 + 5 + 40, "{}", p.labels.len());
        assert_layout(&p);
    }

    #[test]
    fn the_strategy_plot_names_each_bar_under_it_and_its_value_above_it() {
        let bars = vec![
            ("recover/ga".to_string(), 71.4),
            ("recover/pso".to_string(), 100.0),
            ("empty".to_string(), f64::NAN),
        ];
        let p = draw_strategies(&bars);
        assert_layout(&p);
        for colour in [COLOURS[0], COLOURS[1], COLOURS[2]] {
            assert!(count(&p.canvas, p.legend, colour) >= 14 * 14);
        }
        let bottom = (TOP + PLOT_H) as i64;
        let slot = PLOT_W / 3.0;
        // After the title, "score" and the five ticks: value then name for each bar.
        for (k, (_, v)) in bars.iter().enumerate() {
            let (value, name) = (p.labels[7 + 2 * k], p.labels[8 + 2 * k]);
            let centre = LEFT + slot * (k as f64 + 0.5);
            for b in [value, name] {
                assert!((b[0] as f64) < centre && (b[2] as f64) > centre, "{b:?}");
                assert!(
                    b[0] as f64 >= LEFT + slot * k as f64,
                    "{b:?} leaves its slot"
                );
            }
            assert!(name[1] > bottom, "name under the axis");
            if v.is_finite() {
                assert!(value[3] < y_of(*v) as i64, "value above its bar");
                // The bar itself, in its colour, right under the value.
                let colour = pixel(&p.canvas, centre as i64, bottom - 2);
                assert_eq!(colour, COLOURS[k]);
            }
        }
        // Long names shrink or are cut so that they stay under their own bars.
        let many: Vec<(String, f64)> = (0..9)
            .map(|k| (format!("a_rather_long_tree_name/planner{k}"), 100.0))
            .collect();
        assert_layout(&draw_strategies(&many));
    }

    #[test]
    fn fitted_text_shrinks_then_cuts_to_the_room() {
        assert_eq!(fitted("abc", 100.0), ("abc".into(), TEXT));
        assert_eq!(fitted("abcdef", 40.0), ("abcdef".into(), 1));
        let (cut, scale) = fitted("abcdefghij", 40.0);
        assert_eq!((cut.as_str(), scale), ("..ghij", 1));
        assert!(f64::from(text_size(&cut, 1).0) <= 40.0);
        assert_eq!(fitted("abc", 0.0), ("..".into(), 1));
    }
}
