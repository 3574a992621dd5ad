//! sos (work in progress)
