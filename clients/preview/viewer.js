// placeholder: the preview viewer (issue 6)
