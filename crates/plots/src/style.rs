//! The look shared by every figure: the font, sizes \[px\], colours and
//! colour ramps.

use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

/// Font family every text element uses (registered from the `dejavu` crate).
pub(crate) const FONT: &str = "sans-serif";
/// Width of every figure \[px\].
pub(crate) const WIDTH: u32 = 1400;
/// Figure title size \[px\].
pub(crate) const TITLE_PX: u32 = 26;
/// Panel (cell) title size \[px\].
pub(crate) const PANEL_TITLE_PX: u32 = 21;
/// Axis description size \[px\].
pub(crate) const DESC_PX: u32 = 17;
/// Tick label size \[px\].
pub(crate) const LABEL_PX: u32 = 15;
/// Grey for infeasible (NaN) cells.
pub(crate) const INFEASIBLE: RGBColor = RGBColor(205, 205, 205);
/// Colour ramp for occurrence counts (light yellow → dark red).
const COUNT_RAMP: [RGBColor; 4] = [
    RGBColor(255, 237, 160),
    RGBColor(254, 178, 76),
    RGBColor(240, 59, 32),
    RGBColor(128, 0, 38),
];

/// Registers the bundled DejaVu Sans (regular and bold) as [`FONT`], once.
pub(crate) fn register_fonts() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        // A bundled, valid TTF: registration cannot fail in practice, and if it
        // did the text would only fall back to plotters' error at draw time.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// The figure title font (bold).
pub(crate) fn title_font() -> TextStyle<'static> {
    (FONT, TITLE_PX, FontStyle::Bold).into_text_style(&(WIDTH, 1))
}

/// The panel (cell) title font.
pub(crate) fn panel_font() -> TextStyle<'static> {
    (FONT, PANEL_TITLE_PX).into_text_style(&(WIDTH, 1))
}

/// The viridis ramp over `lo..hi` (values outside are clamped).
pub(crate) fn viridis(lo: f64, hi: f64) -> impl Fn(f64) -> RGBColor {
    move |v: f64| {
        let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
        ViridisRGB::get_color(t)
    }
}

/// The occurrence ramp ([`COUNT_RAMP`], linear between its stops) over `0..max`.
pub(crate) fn count_ramp(max: f64) -> impl Fn(f64) -> RGBColor {
    move |v: f64| {
        let t = (v / max).clamp(0.0, 1.0) * (COUNT_RAMP.len() - 1) as f64;
        let k = (t.floor() as usize).min(COUNT_RAMP.len() - 2);
        let f = t - k as f64;
        let (a, b) = (COUNT_RAMP[k], COUNT_RAMP[k + 1]);
        let mix = |x: u8, y: u8| (x as f64 + f * (y as f64 - x as f64)).round() as u8;
        RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramps_span_their_stops_and_clamp() {
        let ramp = count_ramp(3.0);
        assert_eq!(ramp(0.0), COUNT_RAMP[0]);
        assert_eq!(ramp(1.0), COUNT_RAMP[1]);
        assert_eq!(ramp(3.0), COUNT_RAMP[3]);
        assert_eq!(ramp(99.0), COUNT_RAMP[3]);
        let v = viridis(10.0, 20.0);
        assert_eq!(v(5.0), v(10.0));
        assert_eq!(v(25.0), v(20.0));
        assert_ne!(v(10.0), v(20.0));
    }
}
