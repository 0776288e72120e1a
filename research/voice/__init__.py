"""Voice recipes: training of the shipped back-ends (kws, embed, fusion, fusion-embed,
fusion-whisper), their speaker-grouped cross-validation and the pools they are scored on."""
