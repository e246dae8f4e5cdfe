//! The paper's data-collection protocol on the virtual TSM (section 4.2). Owned by the robot work.
