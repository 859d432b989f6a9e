//! The mutator: from a seed input, a few stacked byte-level edits chosen by a seeded random stream.
//!
//! Every iteration of a campaign draws its own generator from `(campaign seed, iteration)` alone
//! ([`Mutator::for_iteration`]), so any one input can be made again without replaying the ones before it: that is how a
//! crash that kills the process (an abort, a stack overflow) is found again input by input (see [`crate::runner`]).
//!
//! The edits are the classic ones of byte fuzzers (AFL's havoc stage): flip a bit, set a byte to a boundary value,
//! delete, duplicate or insert a range, truncate, overwrite 1/2/4/8 bytes with a boundary integer in either byte
//! order, splice in a range of another seed, insert a token of the target's dictionary. Text formats get one more:
//! replace a run of digits by a boundary number (`0`, `-1`, `NaN`, `1e308`, `4294967296`, ...), because a size or a
//! count in a header is where parsers go wrong.

/// Longest input a mutation may produce (bytes): well above every seed, small enough that one execution stays
/// in microseconds to milliseconds.
pub const MAX_INPUT_BYTES: usize = 256 * 1024;

/// Most edits stacked on one seed in one iteration (AFL stacks up to 2^7; a handful keeps inputs near valid).
const MAX_STACKED_EDITS: u32 = 8;

/// Numbers that break size and count arithmetic, as text.
const BOUNDARY_NUMBERS: &[&str] = &[
    "0",
    "-0",
    "1",
    "-1",
    "2",
    "3",
    "255",
    "256",
    "65535",
    "65536",
    "2147483647",
    "2147483648",
    "-2147483649",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "9223372036854775808",
    "18446744073709551615",
    "18446744073709551616",
    "100000000",
    "1e308",
    "-1e308",
    "1e309",
    "1e-320",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "0.0",
    "0.5",
    "1.0000000000000002",
    "",
];

/// Bytes that end tokens or change their meaning in the text formats lusar reads.
const BOUNDARY_BYTES: &[u8] = b"\0\n\r\t \"'=:,;[]{}<>/\\-+.#%&!*|0179eE\x7f\x80\xc3\xff";

/// A SplitMix64 generator: tiny, fast and of good enough quality for choosing edits (Steele, Lea & Flood 2014).
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number in `0..n` (`0` when `n == 0`).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }

    /// True with probability `1 / n`.
    pub fn one_in(&mut self, n: usize) -> bool {
        self.below(n) == 0
    }
}

/// Makes the inputs of one campaign.
#[derive(Debug)]
pub struct Mutator<'a> {
    rng: SplitMix64,
    seeds: &'a [Vec<u8>],
    dictionary: &'a [&'a [u8]],
}

impl<'a> Mutator<'a> {
    /// The mutator of iteration `iteration` of the campaign with seed `campaign_seed`: its stream depends on these
    /// two numbers only.
    pub fn for_iteration(
        campaign_seed: u64,
        iteration: u64,
        seeds: &'a [Vec<u8>],
        dictionary: &'a [&'a [u8]],
    ) -> Self {
        let mut mix =
            SplitMix64::new(campaign_seed ^ iteration.wrapping_mul(0xD6E8_FEB8_6659_FD93));
        let rng = SplitMix64::new(mix.next_u64());
        Self {
            rng,
            seeds,
            dictionary,
        }
    }

    /// The iteration's input: a seed (chosen uniformly) under 1 to [`MAX_STACKED_EDITS`] edits, fewer more often;
    /// `fix_up` (a target's checksum repair) is applied half the time so that both the checksum test and what lies
    /// behind it are exercised.
    pub fn input(&mut self, fix_up: Option<fn(&mut [u8])>) -> Vec<u8> {
        let mut data = match self.seeds.len() {
            0 => Vec::new(),
            n => self.seeds[self.rng.below(n)].clone(),
        };
        // Edits: 1 + the number of trailing ones of a random word, capped: 1 half the time, 2 a quarter, ...
        let stacked = 1 + (self.rng.next_u64().trailing_ones()).min(MAX_STACKED_EDITS - 1);
        for _ in 0..stacked {
            self.edit(&mut data);
        }
        data.truncate(MAX_INPUT_BYTES);
        if let Some(fix) = fix_up
            && self.rng.one_in(2)
        {
            fix(&mut data);
        }
        data
    }

    fn edit(&mut self, data: &mut Vec<u8>) {
        let len = data.len();
        match self.rng.below(12) {
            0 if len > 0 => {
                let i = self.rng.below(len);
                data[i] ^= 1 << self.rng.below(8);
            }
            1 if len > 0 => {
                let i = self.rng.below(len);
                data[i] = BOUNDARY_BYTES[self.rng.below(BOUNDARY_BYTES.len())];
            }
            2 if len > 0 => {
                let (start, end) = self.range(len);
                data.drain(start..end);
            }
            3 if len > 0 => {
                let (start, end) = self.range(len);
                let copy = data[start..end].to_vec();
                let at = self.rng.below(len + 1);
                data.splice(at..at, copy);
            }
            4 => {
                let n = 1 + self.rng.below(16);
                let at = self.rng.below(len + 1);
                let bytes: Vec<u8> = (0..n).map(|_| self.rng.next_u64() as u8).collect();
                data.splice(at..at, bytes);
            }
            5 if len > 0 => {
                let at = self.rng.below(len);
                data.truncate(at);
            }
            6 if len >= 8 => self.boundary_integer(data),
            7 if !self.seeds.is_empty() => {
                let other = &self.seeds[self.rng.below(self.seeds.len())];
                if !other.is_empty() {
                    let (start, end) = self.range(other.len());
                    let at = self.rng.below(len + 1);
                    data.splice(at..at, other[start..end].iter().copied());
                }
            }
            8 if !self.dictionary.is_empty() => {
                let token = self.dictionary[self.rng.below(self.dictionary.len())];
                let at = self.rng.below(len + 1);
                data.splice(at..at, token.iter().copied());
            }
            9 | 10 => self.replace_number(data),
            _ => {
                // Repeat a line (or a range): counts and duplicated keys.
                if len > 0 {
                    let at = self.rng.below(len);
                    let start = data[..at]
                        .iter()
                        .rposition(|&b| b == b'\n')
                        .map_or(0, |p| p + 1);
                    let end = data[at..]
                        .iter()
                        .position(|&b| b == b'\n')
                        .map_or(len, |p| at + p + 1);
                    let line = data[start..end].to_vec();
                    let times = 1 + self.rng.below(4);
                    for _ in 0..times {
                        data.splice(end..end, line.iter().copied());
                    }
                }
            }
        }
    }

    /// A range `start..end` inside `0..len`, short more often than long.
    fn range(&mut self, len: usize) -> (usize, usize) {
        let start = self.rng.below(len);
        let max = len - start;
        let span = if self.rng.one_in(4) {
            1 + self.rng.below(max)
        } else {
            1 + self.rng.below(max.min(16))
        };
        (start, start + span)
    }

    fn boundary_integer(&mut self, data: &mut [u8]) {
        const VALUES: &[u64] = &[
            0,
            1,
            0x7F,
            0x80,
            0xFF,
            0x7FFF,
            0x8000,
            0xFFFF,
            0x7FFF_FFFF,
            0x8000_0000,
            0xFFFF_FFFF,
            0x7FFF_FFFF_FFFF_FFFF,
            0x8000_0000_0000_0000,
            u64::MAX,
        ];
        let width = [1usize, 2, 4, 8][self.rng.below(4)];
        let at = self.rng.below(data.len() + 1 - width);
        let mut v = VALUES[self.rng.below(VALUES.len())];
        if self.rng.one_in(4) {
            v = v.wrapping_add(self.rng.below(3) as u64).wrapping_sub(1);
        }
        let bytes = if self.rng.one_in(2) {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        };
        let field = if self.rng.one_in(2) {
            &bytes[8 - width..]
        } else {
            &bytes[..width]
        };
        data[at..at + width].copy_from_slice(field);
    }

    /// Replaces a run of ASCII digits (with its sign, point and exponent) by a boundary number; inserts one when
    /// the input has no digits.
    fn replace_number(&mut self, data: &mut Vec<u8>) {
        let number = BOUNDARY_NUMBERS[self.rng.below(BOUNDARY_NUMBERS.len())].as_bytes();
        let digits: Vec<usize> = data
            .iter()
            .enumerate()
            .filter(|(_, b)| b.is_ascii_digit())
            .map(|(i, _)| i)
            .collect();
        if digits.is_empty() {
            let at = self.rng.below(data.len() + 1);
            data.splice(at..at, number.iter().copied());
            return;
        }
        let pick = digits[self.rng.below(digits.len())];
        let is_num = |b: u8| b.is_ascii_digit() || matches!(b, b'.' | b'-' | b'+' | b'e' | b'E');
        let start = data[..pick]
            .iter()
            .rposition(|&b| !is_num(b))
            .map_or(0, |p| p + 1);
        let end = data[pick..]
            .iter()
            .position(|&b| !is_num(b))
            .map_or(data.len(), |p| pick + p);
        data.splice(start..end, number.iter().copied());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_iteration_is_reproducible_from_its_number_alone() {
        let seeds = vec![b"DimSize = 8 6 3\nElementType = MET_UCHAR\n".to_vec()];
        let dict: &[&[u8]] = &[b"NDims"];
        let a = Mutator::for_iteration(7, 12345, &seeds, dict).input(None);
        let b = Mutator::for_iteration(7, 12345, &seeds, dict).input(None);
        let c = Mutator::for_iteration(7, 12346, &seeds, dict).input(None);
        assert_eq!(a, b);
        assert_ne!(a, c, "neighbouring iterations should differ");
    }

    #[test]
    fn mutations_change_inputs_and_stay_bounded() {
        let seeds = vec![b"width: 640\nheight: 480\n".to_vec(); 2];
        let mut changed = 0;
        for i in 0..2000 {
            let out = Mutator::for_iteration(1, i, &seeds, &[]).input(None);
            assert!(out.len() <= MAX_INPUT_BYTES);
            changed += usize::from(out != seeds[0]);
        }
        assert!(
            changed > 1800,
            "only {changed} of 2000 inputs differ from the seed"
        );
    }
}
