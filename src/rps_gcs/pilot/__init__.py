"""The pilot's reference: scripted stick profiles through the paper's second-order prefilter."""
