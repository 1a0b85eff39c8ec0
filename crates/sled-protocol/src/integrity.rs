//! Checksums that bind a shot to its test and profile: the profile CRC, the
//! test token, and the end-to-end CRC-8 on `HOST_Arm` and `HOST_Fire`.
//!
//! - **Profile CRC**: CRC-32/ISO-HDLC (zlib's `crc32`) over the profile's
//!   samples exactly as they go on the wire, raw little-endian `i16` counts
//!   in order.
//! - **Test token**: CRC-32/ISO-HDLC over the test definition's bytes
//!   followed by the profile CRC (4 bytes, little-endian). A different test,
//!   or the same test with another profile, gives another token.
//! - **E2E CRC**: CRC-8/SAE-J1850 over the 11-bit identifier (2 bytes,
//!   little-endian) and every payload byte before the CRC byte, which is the
//!   last byte. It catches a frame composed wrongly by software; the bus CRC
//!   already covers transmission errors.

use crc::{CRC_8_SAE_J1850, CRC_32_ISO_HDLC, Crc};

use crate::codec::CanMessage;
use crate::frame::CanId;
use crate::msg::{HostArm, HostFire};

pub(crate) static CRC32: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);
static CRC8: Crc<u8> = Crc::<u8>::new(&CRC_8_SAE_J1850);

/// CRC-32 of raw profile samples (wire counts).
pub fn profile_crc(raw_samples: &[i16]) -> u32 {
    let mut d = CRC32.digest();
    for s in raw_samples {
        d.update(&s.to_le_bytes());
    }
    d.finalize()
}

/// The 32-bit test token of a test definition and an uploaded profile.
pub fn test_token(test_definition: &[u8], profile_crc: u32) -> u32 {
    let mut d = CRC32.digest();
    d.update(test_definition);
    d.update(&profile_crc.to_le_bytes());
    d.finalize()
}

fn id_bytes(id: CanId) -> [u8; 2] {
    ((id.raw() & 0xFFFF) as u16).to_le_bytes()
}

/// The E2E CRC-8 of a payload whose last byte is the CRC.
pub fn e2e_crc8(id: CanId, payload: &[u8]) -> u8 {
    let body = payload.split_last().map(|(_, b)| b).unwrap_or(&[]);
    let mut d = CRC8.digest();
    d.update(&id_bytes(id));
    d.update(body);
    d.finalize()
}

/// Whether the last byte of a payload is its E2E CRC-8.
pub fn e2e_valid(id: CanId, payload: &[u8]) -> bool {
    payload
        .last()
        .is_some_and(|crc| *crc == e2e_crc8(id, payload))
}

fn crc_ok<M: CanMessage>(m: &M) -> bool {
    let mut buf = [0u8; 64];
    let data = &mut buf[..M::LEN];
    m.encode_data(data).is_ok() && e2e_valid(M::ID, data)
}

// Building a sealed HOST_Arm/HOST_Fire is `crate::secoc`'s: the E2E CRC
// is filled after the authentication code it covers.
impl HostArm {
    /// Whether `e2e_crc` matches the rest of the message.
    pub fn e2e_ok(&self) -> bool {
        crc_ok(self)
    }
}

impl HostFire {
    /// Whether `e2e_crc` matches the rest of the message.
    pub fn e2e_ok(&self) -> bool {
        crc_ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_parameters_are_the_catalogue_ones() {
        assert_eq!(CRC32.checksum(b"123456789"), 0xCBF4_3926);
        assert_eq!(CRC8.checksum(b"123456789"), 0x4B);
    }

    #[test]
    fn token_depends_on_test_and_profile() {
        let a = test_token(b"test A", 1);
        assert_ne!(a, test_token(b"test B", 1));
        assert_ne!(a, test_token(b"test A", 2));
        assert_eq!(a, test_token(b"test A", 1));
    }

    #[test]
    fn profile_crc_is_over_little_endian_counts() {
        assert_eq!(
            profile_crc(&[0x0102, -1]),
            CRC32.checksum(&[0x02, 0x01, 0xFF, 0xFF])
        );
    }

    #[test]
    fn sealed_commands_verify_and_tampering_breaks_them() {
        let k = crate::secoc::RigKey::TEST;
        let arm = HostArm::signed(&k, 0xDEAD_BEEF, 0x1234_5678, 30, 5).unwrap();
        assert!(arm.e2e_ok());
        assert!(
            !HostArm {
                token: 0xDEAD_BEEE,
                ..arm
            }
            .e2e_ok()
        );
        let fire = HostFire::signed(&k, 0xDEAD_BEEF, 7, 5).unwrap();
        assert!(fire.e2e_ok());
        assert!(
            !HostFire {
                arm_session: 8,
                ..fire
            }
            .e2e_ok()
        );
        assert!(
            !HostFire {
                e2e_crc: fire.e2e_crc ^ 1,
                ..fire
            }
            .e2e_ok()
        );
    }
}
