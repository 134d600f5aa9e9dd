float32 c
