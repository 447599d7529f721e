//! Running a study as the paper did (Appx. B.3): the protocol file and the
//! participant's payout ledger.
//!
//! - [`protocol`]: the study TOML, checked.
//! - [`ledger`]: stake, leases and earnings.

pub mod ledger;
pub mod protocol;
