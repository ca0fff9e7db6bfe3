//! Feetech SMS/STS protocol for cdpr (being written for issue 3).
#![cfg_attr(not(feature = "std"), no_std)]
