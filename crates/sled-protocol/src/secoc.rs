//! Authentication of the frames that arm and fire, after AUTOSAR SecOC:
//! an authenticator over the data id, the authentic payload and the
//! freshness value, truncated to fit the frame.
//!
//! - **Algorithm**: HMAC-SHA-256 under the 128-bit rig key ([`RigKey`]),
//!   truncated to its first 48 bits (little-endian into the `Mac` signal).
//!   SecOC allows CMAC-AES-128 or HMAC-SHA-256; HMAC needs no block cipher
//!   and its truncation is standard (RFC 2104 §5).
//! - **Input**: the 11-bit identifier (2 bytes, little-endian) followed by
//!   every payload byte before `Mac`. That payload holds the freshness
//!   value the sled announced (`HOST_Arm.Challenge`, `HOST_Fire.FireNonce`),
//!   so a code is good for one challenge only, and the id separates an arm's
//!   code from a fire's.
//! - **Why 48 bits**: a forger without the key must guess; every guess is a
//!   frame on the bus that the sled refuses and counts (`BadMac`), and the
//!   challenge it guessed for lasts one arming. 2⁻⁴⁸ per frame is far below
//!   any other cause of a false fire.
//!
//! Pure: the key comes in as bytes; reading key files is `sled-config`'s.

use std::fmt;

use hmac::{Hmac, Mac as _};
use sha2::Sha256;

use crate::Error;
use crate::codec::CanMessage;
use crate::frame::CanId;
use crate::integrity::e2e_crc8;
use crate::msg::{HostArm, HostFire};

/// Bytes of a rig key.
pub const KEY_LEN: usize = 16;
/// Bits of the truncated authentication code on the wire.
pub const MAC_BITS: u32 = 48;
/// First byte of `HOST_Arm.Mac`: bytes before it are authenticated.
pub const ARM_MAC_BYTE: usize = 13;
/// First byte of `HOST_Fire.Mac`: bytes before it are authenticated.
pub const FIRE_MAC_BYTE: usize = 10;

/// The key a rig's host and sled node share. Its `Debug` never shows it.
#[derive(Clone, PartialEq, Eq)]
pub struct RigKey([u8; KEY_LEN]);

impl fmt::Debug for RigKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("RigKey(..)")
    }
}

impl RigKey {
    /// The public test key of the userspace virtual bus. Its bytes are in
    /// this source, so anyone can sign with it: `sled-config` accepts it
    /// only for a `vbus:` interface, never for SocketCAN.
    pub const TEST: RigKey = RigKey(*b"sledctl-test-key");

    pub fn from_bytes(bytes: [u8; KEY_LEN]) -> Self {
        RigKey(bytes)
    }

    /// A key written as 32 hexadecimal digits (surrounding white space
    /// allowed), as in a rig's key file.
    pub fn from_hex(text: &str) -> Result<Self, Error> {
        let t = text.trim();
        if t.len() != 2 * KEY_LEN || !t.bytes().all(|b| b.is_ascii_hexdigit()) {
            let what = if t.is_empty() {
                "nothing".to_string()
            } else if t.bytes().all(|b| b.is_ascii_hexdigit()) {
                format!("{} hex digits", t.len())
            } else {
                format!("{} characters, not all hex digits", t.chars().count())
            };
            return Err(Error::BadKey(format!(
                "expected 32 hex digits (a 128-bit key), found {what}"
            )));
        }
        let mut out = [0u8; KEY_LEN];
        for (i, b) in out.iter_mut().enumerate() {
            *b = u8::from_str_radix(&t[2 * i..2 * i + 2], 16)
                .map_err(|e| Error::BadKey(e.to_string()))?;
        }
        Ok(RigKey(out))
    }

    /// The key as 32 lowercase hex digits (for a new key file).
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The truncated authentication code of `authentic` bytes under `id`.
    pub fn mac48(&self, id: CanId, authentic: &[u8]) -> u64 {
        // HMAC accepts keys of any length; 16 bytes cannot fail.
        let Ok(mut h) = Hmac::<Sha256>::new_from_slice(&self.0) else {
            return 0;
        };
        h.update(&((id.raw() & 0xFFFF) as u16).to_le_bytes());
        h.update(authentic);
        let tag = h.finalize().into_bytes();
        let mut b = [0u8; 8];
        b[..6].copy_from_slice(&tag[..6]);
        u64::from_le_bytes(b)
    }
}

/// Encodes `m`, then fills its MAC (over bytes before `mac_byte`) and E2E
/// CRC (last byte) through `set`.
fn seal<M: CanMessage>(
    key: &RigKey,
    m: &mut M,
    mac_byte: usize,
    set: impl Fn(&mut M, u64, u8),
) -> Result<(), Error> {
    set(m, 0, 0);
    let mut buf = [0u8; 64];
    m.encode_data(&mut buf[..M::LEN])?;
    let mac = key.mac48(M::ID, &buf[..mac_byte]);
    set(m, mac, 0);
    m.encode_data(&mut buf[..M::LEN])?;
    let crc = e2e_crc8(M::ID, &buf[..M::LEN]);
    set(m, mac, crc);
    Ok(())
}

fn mac_matches<M: CanMessage>(key: &RigKey, m: &M, mac_byte: usize, mac: u64) -> bool {
    let mut buf = [0u8; 64];
    m.encode_data(&mut buf[..M::LEN]).is_ok() && key.mac48(M::ID, &buf[..mac_byte]) == mac
}

impl HostArm {
    /// An arm command echoing `challenge`, signed under `key`, with its
    /// E2E CRC.
    pub fn signed(
        key: &RigKey,
        token: u32,
        profile_crc: u32,
        arm_window_s: u8,
        challenge: u32,
    ) -> Result<Self, Error> {
        let mut m = Self {
            token,
            profile_crc,
            arm_window_s,
            challenge,
            mac: 0,
            e2e_crc: 0,
        };
        seal(key, &mut m, ARM_MAC_BYTE, |m, mac, crc| {
            m.mac = mac;
            m.e2e_crc = crc;
        })?;
        Ok(m)
    }

    /// Whether `mac` is the code of the rest of the frame under `key`.
    pub fn mac_ok(&self, key: &RigKey) -> bool {
        mac_matches(key, self, ARM_MAC_BYTE, self.mac)
    }
}

impl HostFire {
    /// A fire command echoing the session and nonce the sled announced
    /// when it armed, signed under `key`, with its E2E CRC.
    pub fn signed(
        key: &RigKey,
        token: u32,
        arm_session: u16,
        fire_nonce: u32,
    ) -> Result<Self, Error> {
        let mut m = Self {
            token,
            arm_session,
            fire_nonce,
            mac: 0,
            e2e_crc: 0,
        };
        seal(key, &mut m, FIRE_MAC_BYTE, |m, mac, crc| {
            m.mac = mac;
            m.e2e_crc = crc;
        })?;
        Ok(m)
    }

    /// Whether `mac` is the code of the rest of the frame under `key`.
    pub fn mac_ok(&self, key: &RigKey) -> bool {
        mac_matches(key, self, FIRE_MAC_BYTE, self.mac)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mac_byte_in_dbc(message: &str) -> usize {
        let db = crate::builtin().unwrap();
        let m = db.messages.iter().find(|m| m.name == message).unwrap();
        let s = m.signals.iter().find(|s| s.name == "Mac").unwrap();
        assert_eq!(s.size, MAC_BITS, "{message}.Mac width");
        assert_eq!(s.start_bit % 8, 0, "{message}.Mac starts on a byte");
        s.start_bit as usize / 8
    }

    #[test]
    fn mac_offsets_are_the_dbc_ones() {
        assert_eq!(mac_byte_in_dbc("HOST_Arm"), ARM_MAC_BYTE);
        assert_eq!(mac_byte_in_dbc("HOST_Fire"), FIRE_MAC_BYTE);
    }

    #[test]
    fn hmac_is_the_rfc_4231_one() {
        // RFC 4231 test case 2 ("Jefe"), first 48 bits, via the same
        // primitive as mac48 (id and data concatenated).
        let mut h = Hmac::<Sha256>::new_from_slice(b"Jefe").unwrap();
        h.update(b"what do ya want for nothing?");
        let tag = h.finalize().into_bytes();
        assert_eq!(&tag[..6], &[0x5b, 0xdc, 0xc1, 0x46, 0xbf, 0x60]);
    }

    #[test]
    fn signed_frames_verify_under_their_key_only() {
        let k = RigKey::from_bytes([7; 16]);
        let other = RigKey::from_bytes([8; 16]);
        let arm = HostArm::signed(&k, 1, 2, 30, 0xC0FFEE).unwrap();
        assert!(arm.mac_ok(&k) && arm.e2e_ok());
        assert!(!arm.mac_ok(&other));
        let moved = HostArm {
            challenge: 0xC0FFEF,
            ..arm
        };
        assert!(!moved.mac_ok(&k));
        let fire = HostFire::signed(&k, 1, 9, 0xBEEF).unwrap();
        assert!(fire.mac_ok(&k) && fire.e2e_ok());
        assert!(!fire.mac_ok(&other));
        assert!(
            !HostFire {
                arm_session: 10,
                ..fire
            }
            .mac_ok(&k)
        );
        assert!(fire.mac < 1 << MAC_BITS);
    }

    #[test]
    fn keys_read_from_hex_and_say_what_is_wrong() {
        let k = RigKey::from_hex(" 000102030405060708090a0B0c0d0e0f\n").unwrap();
        assert_eq!(k.to_hex(), "000102030405060708090a0b0c0d0e0f");
        for (text, says) in [
            ("", "found nothing"),
            ("0011", "found 4 hex digits"),
            ("zz0102030405060708090a0b0c0d0e0f", "not all hex digits"),
        ] {
            let e = RigKey::from_hex(text).unwrap_err().to_string();
            assert!(e.contains(says), "{text:?}: {e}");
        }
        assert_eq!(format!("{:?}", RigKey::TEST), "RigKey(..)");
    }
}
