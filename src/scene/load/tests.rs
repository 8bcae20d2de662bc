//! Tests of the whole loading path.
use super::*;
