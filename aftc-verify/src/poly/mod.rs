//! poly (work in progress)
