//! What people look at: RGB images and PNG, the top-down map, line plots, the paper's figures
//! and tables. No burn: a figure is drawn from numbers the learning layer hands over.

pub mod figures;
pub mod image;
pub mod plot;
pub mod results;
pub mod topdown;
