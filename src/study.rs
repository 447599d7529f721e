//! Running a study as the paper did (Appx. B.3): the protocol file and the
//! participant's payout ledger.
//!
//! - [`protocol`]: the study TOML, checked.
//! - [`ledger`]: stake, leases and earnings.
//! - [`progress`]: where a participant is, saved so a study resumes.

pub mod ledger;
pub mod progress;
pub mod protocol;
