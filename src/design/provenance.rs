//! Provenance of a report: stiffact version, input file hash, date, thread count.

use serde::Serialize;
use sha2::{Digest, Sha256};

/// Where a report comes from, recorded in it: program version, input file and its hash, date,
/// threads.
#[derive(Debug, Clone, Serialize)]
pub struct Provenance {
    /// Version of stiffact that wrote the report (`CARGO_PKG_VERSION`).
    pub stiffact_version: String,
    /// The input file as given on the command line.
    pub input_file: String,
    /// SHA-256 of the input file's bytes, hex.
    pub input_sha256: String,
    /// UTC date and time of the run, ISO 8601.
    pub date_utc: String,
    /// Threads of the rayon pool the run used.
    pub threads: usize,
}

impl Provenance {
    /// The provenance of a run on `input_file` whose bytes are `input_bytes`, dated now (UTC).
    pub fn new(input_file: &str, input_bytes: &[u8]) -> Provenance {
        Provenance {
            stiffact_version: env!("CARGO_PKG_VERSION").to_string(),
            input_file: input_file.to_string(),
            input_sha256: sha256_hex(input_bytes),
            date_utc: utc_now_iso8601(),
            threads: rayon::current_num_threads(),
        }
    }
}

/// SHA-256 of `bytes`, as 64 lower-case hex digits.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// Current UTC time as `YYYY-MM-DDThh:mm:ssZ` (civil-from-days, proleptic Gregorian).
pub fn utc_now_iso8601() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    format_utc(secs)
}

fn format_utc(secs: i64) -> String {
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        (rem % 3600) / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_instants_format_correctly() {
        assert_eq!(format_utc(0), "1970-01-01T00:00:00Z");
        assert_eq!(format_utc(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(format_utc(1_798_243_199), "2026-12-25T23:59:59Z");
    }

    #[test]
    fn sha256_of_abc_is_the_fips_vector() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
