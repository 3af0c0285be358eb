"""Window-based feature tracking (tutorial Section VI): windows (60), edges, SSD (61)-(64),
blobs and ellipses, prediction. Images are 2D arrays (grey, any numeric type); pixel
coordinates are x right, y down, (0, 0) the centre of the top-left pixel."""
