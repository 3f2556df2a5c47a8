//! End-to-end tests of PVTrack across crates live in `end_to_end/` (one test
//! binary, a module per subject); this library is empty. The package also
//! builds the `pvtrack` program under the name `pvtrack-e2e`, for the tests
//! that run it.
