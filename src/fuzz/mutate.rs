//! Mutations of a valid input: each mutant takes one to four of them, chosen at random.

use rand::rngs::SmallRng;
use rand::RngExt as _;

use super::{Target, MAX_INPUT_BYTES};

/// Integers that break size and count fields: zero, one, sign and width boundaries.
const INTERESTING_U32: [u32; 12] = [
    0,
    1,
    0x7f,
    0x80,
    0xff,
    0x7fff,
    0xffff,
    0x1_0000,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_fffe,
    0xffff_ffff,
];

/// What a number in a text format (TOML, glTF JSON) may become.
const INTERESTING_NUMBERS: [&str; 12] = [
    "0",
    "-1",
    "-0.0",
    "1e308",
    "-1e308",
    "1e-320",
    "4294967296",
    "18446744073709551616",
    "nan",
    "inf",
    "2147483647",
    "999999999999",
];

/// One mutant of `input`, which may borrow from `other` (a splice).
pub fn mutate(input: &[u8], other: &[u8], target: Target, rng: &mut SmallRng) -> Vec<u8> {
    let mut data = input.to_vec();
    let text = matches!(target, Target::Scene | Target::Gltf) && !input.starts_with(b"glTF");
    for _ in 0..rng.random_range(1..=4) {
        let kinds = if text { 8 } else { 7 };
        match rng.random_range(0..kinds) {
            0 => flip_bit(&mut data, rng),
            1 => set_byte(&mut data, rng),
            2 => set_interesting_u32(&mut data, rng),
            3 => truncate(&mut data, rng),
            4 => splice(&mut data, other, rng),
            5 => repeat_chunk(&mut data, rng),
            6 => insert_random(&mut data, rng),
            _ => replace_number(&mut data, rng),
        }
    }
    data.truncate(MAX_INPUT_BYTES);
    data
}

fn position(data: &[u8], rng: &mut SmallRng) -> Option<usize> {
    (!data.is_empty()).then(|| rng.random_range(0..data.len()))
}

fn flip_bit(data: &mut [u8], rng: &mut SmallRng) {
    if let Some(i) = position(data, rng) {
        data[i] ^= 1 << rng.random_range(0..8);
    }
}

fn set_byte(data: &mut [u8], rng: &mut SmallRng) {
    if let Some(i) = position(data, rng) {
        data[i] = [0x00, 0xff, 0x7f, 0x80, b'\n', b'"', rng.random()][rng.random_range(0..7)];
    }
}

/// An interesting integer over four bytes, little- or big-endian (EXR headers are little-,
/// Radiance resolutions are text, glb chunk lengths are little-endian).
fn set_interesting_u32(data: &mut [u8], rng: &mut SmallRng) {
    if data.len() < 4 {
        return;
    }
    let i = rng.random_range(0..=data.len() - 4);
    let value = INTERESTING_U32[rng.random_range(0..INTERESTING_U32.len())];
    let bytes = if rng.random() {
        value.to_le_bytes()
    } else {
        value.to_be_bytes()
    };
    data[i..i + 4].copy_from_slice(&bytes);
}

fn truncate(data: &mut Vec<u8>, rng: &mut SmallRng) {
    if let Some(i) = position(data, rng) {
        data.truncate(i);
    }
}

/// The start of this input and the end of another.
fn splice(data: &mut Vec<u8>, other: &[u8], rng: &mut SmallRng) {
    if let (Some(i), Some(j)) = (position(data, rng), position(other, rng)) {
        data.truncate(i);
        data.extend_from_slice(&other[j..]);
    }
}

fn repeat_chunk(data: &mut Vec<u8>, rng: &mut SmallRng) {
    if let Some(i) = position(data, rng) {
        let len = rng.random_range(1..=64.min(data.len() - i));
        let chunk = data[i..i + len].to_vec();
        for _ in 0..rng.random_range(1..=16) {
            data.splice(i..i, chunk.iter().copied());
        }
    }
}

fn insert_random(data: &mut Vec<u8>, rng: &mut SmallRng) {
    let i = position(data, rng).unwrap_or(0);
    let bytes: Vec<u8> = (0..rng.random_range(1..=32))
        .map(|_| rng.random())
        .collect();
    data.splice(i..i, bytes);
}

/// A run of digits (with sign, point and exponent) replaced by an interesting number.
fn replace_number(data: &mut Vec<u8>, rng: &mut SmallRng) {
    let Some(start) = position(data, rng) else {
        return;
    };
    let is_number = |b: u8| b.is_ascii_digit() || matches!(b, b'-' | b'+' | b'.' | b'e' | b'E');
    // The first digit from a random place on, wrapping around.
    let Some(begin) = (start..data.len())
        .chain(0..start)
        .find(|&i| data[i].is_ascii_digit())
    else {
        return;
    };
    let begin = (0..begin)
        .rev()
        .take_while(|&i| is_number(data[i]))
        .last()
        .unwrap_or(begin);
    let end = (begin..data.len())
        .find(|&i| !is_number(data[i]))
        .unwrap_or(data.len());
    let number = INTERESTING_NUMBERS[rng.random_range(0..INTERESTING_NUMBERS.len())];
    data.splice(begin..end, number.bytes());
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng as _;

    use super::*;

    #[test]
    fn numbers_in_text_are_replaced_whole() {
        let mut rng = SmallRng::seed_from_u64(7);
        for _ in 0..200 {
            let mut data = b"width = 256\n".to_vec();
            replace_number(&mut data, &mut rng);
            let text = String::from_utf8(data).unwrap();
            let value = text.trim_start_matches("width = ").trim_end();
            assert!(INTERESTING_NUMBERS.contains(&value), "{text:?}");
        }
    }

    #[test]
    fn mutants_stay_bounded_and_change_the_input() {
        let mut rng = SmallRng::seed_from_u64(1);
        let input = vec![7u8; 4096];
        let changed = (0..100)
            .map(|_| mutate(&input, &input[..100], Target::Exr, &mut rng))
            .inspect(|m| assert!(m.len() <= MAX_INPUT_BYTES))
            .filter(|m| *m != input)
            .count();
        assert!(changed > 80, "{changed} of 100 mutants differ");
    }
}
