//! Writing rendered images: PNG (sRGB, 8 bit) and OpenEXR (linear float), atomically. STUB: owned by the texture helper.
