# Placeholder until the topic types land.
