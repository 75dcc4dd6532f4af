//! Small, explicitly specified hashes (stable across Rust versions and platforms,
//! unlike `std::collections::hash_map::DefaultHasher`).

/// FNV-1a, 128 bit (offset basis and prime from the FNV specification).
pub fn fnv1a_128(data: &[u8]) -> u128 {
    const OFFSET: u128 = 0x6c62272e07bb014262b821756295c58d;
    const PRIME: u128 = 0x0000000001000000000000000000013B;
    let mut h = OFFSET;
    for &b in data {
        h ^= b as u128;
        h = h.wrapping_mul(PRIME);
    }
    h
}

/// Formats a 128-bit hash as a GUID string "{xxxxxxxx-xxxx-xxxx-xxxx-xxxxxxxxxxxx}".
pub fn guid_string(h: u128) -> String {
    let hex = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), bitwise: only used on
/// FMU-state (de)serialization, where a table is not worth its 1 KiB.
pub fn crc32(data: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in data {
        crc ^= b as u32;
        for _ in 0..8 {
            let mask = (crc & 1).wrapping_neg();
            crc = (crc >> 1) ^ (0xEDB8_8320 & mask);
        }
    }
    !crc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_known_vectors() {
        // Empty input hashes to the offset basis.
        assert_eq!(fnv1a_128(b""), 0x6c62272e07bb014262b821756295c58d);
        // Published FNV-1a 128 test vector for "a".
        assert_eq!(fnv1a_128(b"a"), 0xd228cb696f1a8caf78912b704e4a8964);
    }

    #[test]
    fn crc_known_vector() {
        assert_eq!(crc32(b"123456789"), 0xCBF43926);
    }

    #[test]
    fn guid_format() {
        let g = guid_string(0x0123456789abcdef0011223344556677);
        assert_eq!(g, "{01234567-89ab-cdef-0011-223344556677}");
    }
}
