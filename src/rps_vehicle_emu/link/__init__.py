"""Link cores: pure models of a data link direction that take ``now`` as an argument."""
