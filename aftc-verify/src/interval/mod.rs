//! interval (work in progress)
