// Segment ownership and permission rules (filled in the next commit).
