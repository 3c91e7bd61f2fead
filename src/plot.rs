//! PNG plots of planned and executed walks (being written).
