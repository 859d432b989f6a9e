//! CRC-64 of a message body as OpenIGTLink computes it.
//!
//! The OpenIGTLink header's `CRC` field is "the 64-bit CRC for the body data", with the generator polynomial of
//! ECMA-182 (spec, "Header": <http://openigtlink.org/protocols/v2_header.html>; ECMA-182 Annex B):
//! `x^64 + x^62 + x^57 + x^55 + x^54 + x^53 + x^52 + x^47 + x^46 + x^45 + x^40 + x^39 + x^38 + x^37 + x^35 + x^33 +
//! x^32 + x^31 + x^29 + x^27 + x^24 + x^23 + x^22 + x^21 + x^19 + x^17 + x^13 + x^12 + x^10 + x^9 + x^7 + x^4 + x +
//! 1`, i.e. `0x42F0E1EBA9EA3693` without the `x^64` term, most significant bit first (not reflected), initial value
//! 0 and no final XOR (the catalogue's CRC-64/ECMA-182, check value `0x6C40DF5F0B497347` for `"123456789"`; the
//! reference implementation `igtl_util.c` uses the same table-driven form).
//!
//! Written here rather than taken from the `crc` crate: it is twenty lines, has no dependency, and its table is
//! built at compile time.

/// The ECMA-182 generator polynomial, without its `x^64` term.
pub const POLYNOMIAL: u64 = 0x42F0_E1EB_A9EA_3693;

/// The byte-at-a-time table: entry `b` is the CRC register after shifting byte `b` through an all-zero register.
const TABLE: [u64; 256] = build_table();

const fn build_table() -> [u64; 256] {
    let mut table = [0u64; 256];
    let mut b = 0;
    while b < 256 {
        let mut reg = (b as u64) << 56;
        let mut bit = 0;
        while bit < 8 {
            reg = if reg & (1 << 63) != 0 {
                (reg << 1) ^ POLYNOMIAL
            } else {
                reg << 1
            };
            bit += 1;
        }
        table[b] = reg;
        b += 1;
    }
    table
}

/// CRC-64 ECMA-182 of `bytes`, as the OpenIGTLink header's `CRC` field holds it.
pub fn crc64(bytes: &[u8]) -> u64 {
    crc64_update(0, bytes)
}

/// Continues a CRC over more bytes (`crc64(a ++ b) == crc64_update(crc64(a), b)`).
pub fn crc64_update(mut crc: u64, bytes: &[u8]) -> u64 {
    for &byte in bytes {
        let index = ((crc >> 56) as u8 ^ byte) as usize;
        crc = (crc << 8) ^ TABLE[index];
    }
    crc
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same CRC one bit at a time, straight from the polynomial division: the table must agree with it.
    fn bitwise(bytes: &[u8]) -> u64 {
        let mut reg = 0u64;
        for &byte in bytes {
            reg ^= u64::from(byte) << 56;
            for _ in 0..8 {
                reg = if reg & (1 << 63) != 0 {
                    (reg << 1) ^ POLYNOMIAL
                } else {
                    reg << 1
                };
            }
        }
        reg
    }

    #[test]
    fn known_vectors() {
        // The catalogue check value of CRC-64/ECMA-182.
        assert_eq!(crc64(b"123456789"), 0x6C40_DF5F_0B49_7347);
        // An empty body (GET_ messages) has CRC 0: nothing was divided.
        assert_eq!(crc64(&[]), 0);
        // By hand from the polynomial: the single byte 0x01 is the message x^0; times x^64 it is x^64, whose
        // remainder modulo the generator is the generator's lower 64 bits themselves.
        assert_eq!(crc64(&[0x01]), POLYNOMIAL);
        // 0x02 is x, so x^65 mod G = x * (G - x^64) = POLYNOMIAL << 1, which has no x^64 term to reduce (the
        // polynomial's top bit, x^63, is 0).
        assert_eq!(crc64(&[0x02]), POLYNOMIAL << 1);
    }

    #[test]
    fn table_agrees_with_the_bitwise_division_and_updates_compose() {
        let data: Vec<u8> = (0..1000u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
            .collect();
        assert_eq!(crc64(&data), bitwise(&data));
        let (a, b) = data.split_at(377);
        assert_eq!(crc64_update(crc64(a), b), crc64(&data));
    }
}
