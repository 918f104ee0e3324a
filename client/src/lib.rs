//! The rmuq client library.
