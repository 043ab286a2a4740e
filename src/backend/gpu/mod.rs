//! GPU backend (work in progress; see issue 4).
