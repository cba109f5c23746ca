"""Commands beside the experiments: rendering, the report, MCAP inspection."""
