//! Contacts: support polygon, ZMP, contact wrench cone, force distribution (being written).
