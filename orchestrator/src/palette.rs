//! The robots' colours: one colour per robot id, the same in every figure (`orchestrator plot`,
//! and so `simulate --plot`, `spawn --plot`, `report`, `string-stability`) and in the view's
//! page, which gets them from the server (`/api/meta`'s `palette`) rather than from a list of
//! its own.
//!
//! The palette is Okabe and Ito's colour-blind safe one ("Color Universal Design", 2008) without
//! its black, which the figures keep for the formation's links and the reference: seven colours,
//! told apart with any of the common colour vision deficiencies. Ids beyond the seventh cycle
//! (robot 7 has robot 0's colour); the labels tell them apart.

/// An sRGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Colour(pub u8, pub u8, pub u8);

impl Colour {
    /// `#RRGGBB`, upper case (as the SVG figures write it).
    pub fn hex(self) -> String {
        format!("#{:02X}{:02X}{:02X}", self.0, self.1, self.2)
    }
}

/// The robots' colours, in id order: Okabe-Ito blue, vermillion, bluish green, reddish purple,
/// orange, sky blue, yellow.
pub const PALETTE: [Colour; 7] = [
    Colour(0x00, 0x72, 0xB2),
    Colour(0xD5, 0x5E, 0x00),
    Colour(0x00, 0x9E, 0x73),
    Colour(0xCC, 0x79, 0xA7),
    Colour(0xE6, 0x9F, 0x00),
    Colour(0x56, 0xB4, 0xE9),
    Colour(0xF0, 0xE4, 0x42),
];

/// Robot `id`'s colour, everywhere.
pub fn robot_colour(id: u32) -> Colour {
    PALETTE[id as usize % PALETTE.len()]
}

/// The palette as `#RRGGBB` strings, for the view's page.
pub fn palette_hex() -> Vec<String> {
    PALETTE.iter().map(|c| c.hex()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_id_has_one_colour_and_ids_beyond_the_palette_cycle() {
        assert_eq!(robot_colour(0).hex(), "#0072B2");
        assert_eq!(robot_colour(1).hex(), "#D55E00");
        assert_eq!(robot_colour(2).hex(), "#009E73");
        assert_eq!(robot_colour(7), robot_colour(0));
        assert_eq!(robot_colour(15), robot_colour(1));
        let hex = palette_hex();
        assert_eq!(hex.len(), 7);
        for (i, h) in hex.iter().enumerate() {
            assert!(!hex[..i].contains(h), "{h} twice");
        }
    }
}
