//! The fuzz targets, one file per family of doors, and the writer of their generated seeds.

mod configs;
mod edf;
mod lsl;
mod mcap;
mod messages;
mod models;
mod seeds;
mod trials;
