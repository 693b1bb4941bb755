//! Two-mode squirmer kernel. PENDING (kernel helper).
