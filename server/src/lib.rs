//! The rmuq study service.
